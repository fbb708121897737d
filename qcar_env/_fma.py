"""The fused multiply-add a b + c with one rounding (IEEE 754 fusedMultiplyAdd, ``llvm.fma``),
for the compiled kernel: one instruction on CPUs with FMA (x86-64 since 2013, every ARMv8), and
the same value on every machine and in scalar and SIMD code alike. (numba's
``fastmath={"contract"}`` instead leaves the fusing to the compiler, which fuses a SIMD loop and
its scalar remainder differently: a batch's env would no longer equal the single env bit for
bit.)"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """a b + c rounded once (float64)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen
