"""Where the data that ships with carga lies: the built-in maps and the benchmark courses.

In a checkout (and an editable install) they are the repository's ``maps/`` and
``bench/data/``; a wheel installs them under ``<prefix>/share/carga/`` (``data-files`` in
pyproject.toml). One lookup for every command and the console, instead of each module
walking up from its own ``__file__``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Literal

DataSet = Literal["maps", "bench/data"]

_CHECKOUT = Path(__file__).resolve().parents[1]
_INSTALLED = Path(sys.prefix) / "share" / "carga"


def data_dir(name: DataSet) -> Path:
    """The directory of ``name``: the checkout's, else the installed copy.

    Raises FileNotFoundError naming both places when neither exists (a broken install).
    """
    for root in (_CHECKOUT, _INSTALLED):
        candidate = root / name
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"carga's {name!r} data is neither at {_CHECKOUT / name} (a checkout) nor at "
        f"{_INSTALLED / name} (an install); reinstall carga (pip install .) or run from a clone"
    )


def builtin_map(filename: str) -> Path:
    """One of the maps that ship with carga, e.g. ``warehouse.yaml``."""
    return data_dir("maps") / filename
