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


def _zero_count(op: str) -> Any:
    """An intrinsic counting the leading (``ctlz``) or trailing (``cttz``) zero bits of a
    uint64, 64 for 0, without a branch (LZCNT / TZCNT, or BSR / BSF and a select)."""

    def typer(typingctx: Any, x: Any) -> Any:
        sig = types.uint64(types.uint64)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return getattr(builder, op)(args[0], ir.Constant(ir.IntType(1), 0))

        return sig, codegen

    typer.__name__ = f"_{op}"
    return intrinsic(typer)


ctlz: Any = _zero_count("ctlz")
cttz: Any = _zero_count("cttz")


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
