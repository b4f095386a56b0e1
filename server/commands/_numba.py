"""Start numba's CPU target without SciPy's BLAS, for a short command that runs kernels.

When numba first dispatches a compiled function (even one loaded from its disk cache), it
loads its NumPy implementations, and ``numba.np.arraymath`` checks at import whether SciPy's
BLAS is there by importing ``scipy.linalg.cython_blas``: all of ``scipy.linalg`` and, through
SciPy's array-API layer, much of NumPy's lazily loaded submodules (``numpy.f2py``,
``numpy.testing``): about 0.15-0.2 s of a fresh ``carga plan`` on this host (the README's
speed table has the runs).

The check's answer only selects, for ``np.correlate`` and ``np.convolve`` in compiled code, a
BLAS dot product over a plain loop. carga's kernels call neither (nor anything else BLAS
backs: ``np.dot`` and ``np.linalg`` in compiled code import SciPy themselves when a kernel
using them is typed, so they would still work). NumPy's own ``np.dot`` outside compiled code
uses NumPy's BLAS and is not affected.
"""

from __future__ import annotations

import sys

#: The module whose import numba's BLAS check tries.
_BLAS_MODULE = "scipy.linalg.cython_blas"


def start_numba_without_scipy_blas() -> bool:
    """Import ``numba.np.arraymath`` with SciPy's BLAS hidden (so numba records it as absent),
    unless numba's NumPy layer or that SciPy module is loaded already; whether it hid it.

    A ``None`` in ``sys.modules`` makes that one import fail at once, without importing its
    parent packages; the entry is removed afterwards, so SciPy imports normally from then on.
    Meanwhile any other thread importing ``scipy.linalg`` would fail too: call it from a
    single-threaded command, before it starts threads (not from the console's server).
    """
    if "numba.np.arraymath" in sys.modules or _BLAS_MODULE in sys.modules:
        return False
    sys.modules[_BLAS_MODULE] = None  # type: ignore[assignment]
    try:
        import numba.np.arraymath  # noqa: F401  (its import is the point)
    finally:
        if sys.modules.get(_BLAS_MODULE, 0) is None:
            del sys.modules[_BLAS_MODULE]
    return True
