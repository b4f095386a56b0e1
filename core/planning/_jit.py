"""numba helpers for the grid-search kernels: compile options and a bit-count intrinsic."""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: Options of the JPS kernels: cached on disk, and compiled without numba's reference counting
#: (they allocate nothing), which otherwise costs two atomic operations per array argument
#: per call between compiled functions. A dict so the private ``_nrt`` flag passes typing.
KERNEL: dict[str, Any] = {"cache": True, "_nrt": False}
#: The same, inlined into the caller at numba's level, so no call boundary remains in the loop.
INLINE: dict[str, Any] = {**KERNEL, "inline": "always"}


def _ctlz(typingctx: Any, x: Any) -> Any:
    """Leading zeros of a uint64, 64 for 0 (no branch: LZCNT, or BSR and a select)."""
    sig = types.uint64(types.uint64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ctlz(args[0], ir.Constant(ir.IntType(1), 0))

    return sig, codegen


ctlz: Any = intrinsic(_ctlz)
