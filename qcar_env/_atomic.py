"""An atomic fetch-and-add on an int64 array element, for the compiled parallel step's block
claims (LLVM's ``atomicrmw add``, sequentially consistent)."""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def fetch_add(typingctx, arr, index, value):
    """``arr[index] += value`` as one atomic operation; returns the value before it (``arr``: a
    C-contiguous int64 array; ``index`` is not bounds-checked)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64 and arr.layout == "C"):
        return None
    sig = types.int64(arr, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        ary_ty = signature.args[0]
        ary = context.make_array(ary_ty)(context, builder, args[0])
        index_ = context.cast(builder, args[1], signature.args[1], types.intp)
        ptr = cgutils.get_item_pointer(context, builder, ary_ty, ary, [index_])
        value_ = context.cast(builder, args[2], signature.args[2], types.int64)
        return builder.atomic_rmw("add", ptr, value_, "seq_cst")

    return sig, codegen
