"""carga's server side: the ``carga`` command, the ARCOS link, the runtime and the API."""
