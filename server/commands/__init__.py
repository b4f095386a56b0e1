"""One module per ``carga`` sub-command; each exposes ``register(subparsers)``."""
