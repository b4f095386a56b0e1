"""Moved to :mod:`core.nav.navigator`; this re-export lasts until every caller imports it there."""

from core.nav.navigator import *  # noqa: F403
from core.nav.navigator import __all__ as __all__
