"""numba helpers for the grid-search kernels: compile options, bit-count intrinsics and an
unaligned 8-byte load."""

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


def _cttz(typingctx: Any, x: Any) -> Any:
    """Trailing zeros of a uint64, 64 for 0 (TZCNT, or BSF and a select)."""
    sig = types.uint64(types.uint64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 0))

    return sig, codegen


cttz: Any = intrinsic(_cttz)


def _load8(typingctx: Any, array: Any, index: Any) -> Any:
    """The 8 bytes of a uint8 array from ``index`` on as one little-endian uint64, unaligned
    and unchecked: the caller keeps ``index .. index + 7`` inside the allocation."""
    sig = types.uint64(array, index)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        ptr = builder.bitcast(builder.gep(data, [args[1]]), ir.IntType(64).as_pointer())
        return builder.load(ptr, align=1)

    return sig, codegen


load8: Any = intrinsic(_load8)
