"""The operator console: the viser scene and the dashboard page (imports ``core`` only).

Importing this package does not import viser (``web.scene`` does), so a console without the
scene starts without it.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

#: The dashboard page and its scripts (plain HTML, CSS and JavaScript; no build step).
STATIC_DIR = Path(__file__).resolve().parent / "static"


def viser_client_html() -> Path | None:
    """viser's bundled client page (served at ``/viser/`` by the same-origin relay)."""
    spec = importlib.util.find_spec("viser")
    if spec is None or spec.origin is None:
        return None
    page = Path(spec.origin).parent / "client" / "build" / "index.html"
    return page if page.is_file() else None
