"""Arrays without reference counts, for the single env's step and the block phases.

numba counts the references of every view and of every array argument of an inlined function with
atomic operations, a large part of a one-env step (docs/performance.md). These helpers build arrays
from raw addresses (``carray``) instead: valid only inside the compiled call that receives the
array they view, never returned or stored.
"""

from __future__ import annotations

from numba import carray, njit, types, uintp
from numba.extending import intrinsic


def _pointer_intrinsic(dtype):
    """An intrinsic that makes a pointer to ``dtype`` from an integer address."""

    @intrinsic
    def as_pointer(typingctx, address):
        sig = types.CPointer(dtype)(types.uintp)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return as_pointer


#: a float64 pointer from an integer address; a float32 pointer from one
as_pointer = _pointer_intrinsic(types.float64)
as_f32_pointer = _pointer_intrinsic(types.float32)


@njit(cache=True, inline="always")
def unowned(F, start, shape):
    """F[start:start + prod(shape)].reshape(shape) (F contiguous float64) as an array without a
    reference count, and without numba's reshape, a helper call."""
    return carray(as_pointer(uintp(F.ctypes.data) + uintp(8 * start)), shape)


@njit(cache=True, inline="always")
def flat(A):
    """A C-contiguous 2-D float64 array as a 1-D array, like ``A.reshape(A.size)`` but without
    the reshape helper's call and the view's reference count (``unowned``); ValueError for an
    array that is not C-contiguous."""
    rows, cols = A.shape
    if (cols > 1 and A.strides[1] != 8) or (rows > 1 and A.strides[0] != 8 * cols):
        raise ValueError("the kernel's batch arrays must be C-contiguous")
    return carray(as_pointer(uintp(A.ctypes.data)), A.size)
