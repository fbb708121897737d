"""Counter-based random numbers for the compiled kernel.

Every random quantity inside the kernel (noise roads, sensor noise) is a pure function of a
64-bit key and a counter, so a road is a pure function of (spec, seed, t) and a batch of any
size needs no stored random state. The keys themselves are drawn from the env's seeded
``np_random`` at reset. The mixer is SplitMix64 (Steele, Lea & Flood 2014, "Fast splittable
pseudorandom number generators", OOPSLA).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types, uint64
from numba.extending import intrinsic

from ._fma import fma as _fma

#: SplitMix64's increment of its state per counter (the golden ratio's 64-bit fraction)
GOLDEN = uint64(0x9E3779B97F4A7C15)
_M1 = uint64(0xBF58476D1CE4E5B9)
_M2 = uint64(0x94D049BB133111EB)
_S30 = uint64(30)
_S27 = uint64(27)
_S31 = uint64(31)
_S11 = uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53

#: keys are integers below 2**53 so that they travel exactly in float64 parameter rows
KEY_LIMIT = 2**53


def _bitcast(name: str, src, dst, doc: str):
    """An intrinsic ``name`` that reinterprets the bits of a ``src`` value as a ``dst`` value."""

    def cast(typingctx, x):
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(dst))

        return dst(src), codegen

    cast.__name__ = cast.__qualname__ = name
    cast.__doc__ = doc
    return intrinsic(cast)


_bits = _bitcast("_bits", types.float64, types.uint64, "The IEEE bits of a float64 as a uint64.")
_from_bits = _bitcast("_from_bits", types.uint64, types.float64, "The float64 with the IEEE bits of a uint64.")

_EXP52 = uint64(0x4330000000000000)  # the bits of 2**52
_TWO52 = 4503599627370496.0
_LOW11 = uint64(2047)
_MANTISSA = uint64(0x000FFFFFFFFFFFFF)
_ONE_BITS = uint64(0x3FF0000000000000)
_S52 = uint64(52)


@njit(cache=True, inline="always")
def _small_float(u):
    """float(u) for an integer 0 <= u < 2**52, exactly, from its bits: AVX2 has no instruction
    that converts 64-bit integers, so ``float`` would leave a loop of draws scalar."""
    return _from_bits(u | _EXP52) - _TWO52


@njit(cache=True, inline="always")
def _exact_float(u):
    """float(u) for 0 <= u <= 2**53, exactly: float(u >> 11) 2048 + float(u & 2047)."""
    return _small_float(u >> _S11) * 2048.0 + _small_float(u & _LOW11)


@njit(cache=True, inline="always")
def key_bits(key: float) -> uint64:
    """The integer of a key (a float64 holding an integer < 2**53), for the ``*_bits`` draws:
    converted once per key instead of once per draw."""
    return uint64(np.int64(key))


@njit(cache=True, inline="always")
def weyl(k: uint64, counter: int) -> uint64:
    """SplitMix64's state for (key integer k, counter): k + (counter + 1) golden (mod 2^64).
    Counter c + j has the state weyl(k, c) + j golden: a loop of consecutive counters adds a
    constant instead of multiplying (AVX2 has no 64-bit vector multiplication)."""
    return k + (uint64(counter) + uint64(1)) * GOLDEN


@njit(cache=True, inline="always")
def finalize(z: uint64) -> uint64:
    """SplitMix64's output function of the state z."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def mix_bits(k: uint64, counter: int) -> uint64:
    """SplitMix64 output for (key integer k, counter)."""
    return finalize(weyl(k, counter))


@njit(cache=True, inline="always")
def mix(key: float, counter: int) -> uint64:
    """SplitMix64 output for (key, counter); ``key`` is a float64 holding an integer < 2**53."""
    return mix_bits(key_bits(key), counter)


@njit(cache=True, inline="always")
def uniform_bits(k: uint64, counter: int) -> float:
    """``uniform`` of the key integer k."""
    return uniform_of(mix_bits(k, counter))


@njit(cache=True, inline="always")
def uniform_of(m: uint64) -> float:
    """The uniform of the SplitMix64 output m: (float(m >> 11) + 1) 2^-53."""
    return (_exact_float(m >> _S11) + 1.0) * _INV53


@njit(cache=True, inline="always")
def uniform(key: float, counter: int) -> float:
    """Uniform draw in (0, 1]: (float(mix >> 11) + 1) 2^-53."""
    return uniform_bits(key_bits(key), counter)


_ONE = uint64(1)
_SQRT2 = math.sqrt(2.0)
_TWO_PI = 2.0 * math.pi


# fdlibm's minimax coefficients (e_log.c, k_sin.c, k_cos.c; Sun Microsystems 1993, as in FreeBSD
# msun): ln(1 + f) on |s| <= 0.1716, s = f/(2 + f), and sin, cos on |x| <= pi/4, within 1 ulp
_LG1, _LG2, _LG3, _LG4 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01, 2.222219843214978396e-01
_LG5, _LG6, _LG7 = 1.818357216161805012e-01, 1.531383769920937332e-01, 1.479819860511658591e-01
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True, inline="always")
def _ln_uniform_bits(k: uint64, counter: int) -> float:
    """``_ln_uniform`` of the key integer k."""
    return _ln_uniform_of(mix_bits(k, counter))


@njit(cache=True, inline="always")
def _ln_uniform_of(m: uint64) -> float:
    """ln of the uniform of the SplitMix64 output m (``_ln_uniform``)."""
    q = (m >> _S11) + _ONE  # 1 <= q <= 2**53
    b = _bits(_exact_float(q))
    y = _from_bits((b & _MANTISSA) | _ONE_BITS)  # q 2^-e in [1, 2), e = floor(log2 q)
    ef = _small_float(b >> _S52) - 1076.0  # e - 53: the biased exponent less 1023 + 53
    if y > _SQRT2:
        y = 0.5 * y
        ef += 1.0
    f = y - 1.0  # exact
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * _fma(w, _fma(w, _LG6, _LG4), _LG2)
    t2 = z * _fma(w, _fma(w, _fma(w, _LG7, _LG5), _LG3), _LG1)
    hfsq = 0.5 * f * f
    return ef * _LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + ef * _LN2_LO)) - f)


@njit(cache=True, inline="always")
def _ln_uniform(key: float, counter: int) -> float:
    """ln of ``uniform(key, counter)``, by arithmetic only (so that a loop of draws compiles to
    SIMD code): u = q 2^-53 with the integer q = y 2^e, y in [1, 2) (the exponent and mantissa
    of float(q), exact, read from its bits); y folded into [1/sqrt 2, sqrt 2), and ln y =
    ln(1 + f) as fdlibm's ``__ieee754_log`` forms it: s = f/(2 + f), a minimax polynomial in s^2
    split into two chains of even and odd powers (short dependency chains: the loop of draws
    is bound by their latency), e ln 2 in two parts. Within 1 ulp of math.log."""
    return _ln_uniform_bits(key_bits(key), counter)


@njit(cache=True, inline="always")
def sincos_turn(v: float) -> tuple[float, float]:
    """(sin 2πv, cos 2πv) by arithmetic only: v = q/4 + r with |r| <= 1/8, sin and cos of
    φ = 2πr by fdlibm's kernels (``__kernel_sin``, ``__kernel_cos``: minimax polynomials to φ^13
    and φ^14, each within 1 ulp on |φ| <= π/4), then the quadrant q."""
    q = np.floor(4.0 * v + 0.5)  # (a float: math.floor gives an integer, converted back and forth)
    phi = _TWO_PI * (v - 0.25 * q)
    z = phi * phi
    w = z * z
    r = _fma(z * w, _fma(z, _S6, _S5), _fma(z, _fma(z, _S4, _S3), _S2))
    sn = _fma(z * phi, _fma(z, r, _S1), phi)
    r = _fma(w * w, _fma(z, _fma(z, _C6, _C5), _C4), z * _fma(z, _fma(z, _C3, _C2), _C1))
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + z * r)
    # the quadrant k = q mod 4: (sin, cos) = (sn, cs), (cs, -sn), (-sn, -cs), (-cs, sn) for
    # k = 0..3, selected in floating point (exact for these small integers): AVX2 has no
    # conversion of doubles to 64-bit integers, so int(q) left four scalar conversions per SIMD
    # iteration of a loop of draws
    k = q - 4.0 * np.floor(0.25 * q)
    odd = k == 1.0 or k == 3.0
    s_sign = -1.0 if k >= 2.0 else 1.0
    c_sign = -1.0 if k == 1.0 or k == 2.0 else 1.0
    return s_sign * (cs if odd else sn), c_sign * (sn if odd else cs)


@njit(cache=True, inline="always")
def normal_pair_bits(k: uint64, counter: int) -> tuple[float, float]:
    """``normal_pair`` of the key integer k (``key_bits``)."""
    return normal_pair_weyl(weyl(k, counter))


@njit(cache=True, inline="always")
def normal_pair_weyl(z: uint64) -> tuple[float, float]:
    """``normal_pair`` of the SplitMix64 state z = ``weyl(k, counter)``."""
    rad = math.sqrt(-2.0 * _ln_uniform_of(finalize(z)))
    sn, cs = sincos_turn(uniform_of(finalize(z + GOLDEN)))
    return rad * cs, rad * sn


@njit(cache=True, inline="always")
def normal_pair(key: float, counter: int) -> tuple[float, float]:
    """``(normal(key, c), normal(key, c + 1))`` for an even counter c: both outputs of one
    Box-Muller pair, computed once."""
    return normal_pair_bits(key_bits(key), counter)


@njit(cache=True, inline="always")
def normal_bits(k: uint64, counter: int) -> float:
    """``normal`` of the key integer k (``key_bits``)."""
    z0, z1 = normal_pair_bits(k, 2 * (counter >> 1))
    return z0 if counter & 1 == 0 else z1


@njit(cache=True, inline="always")
def normal(key: float, counter: int) -> float:
    """Standard normal draw: one output of the Box-Muller transform of the uniforms of counters
    2p and 2p + 1, p = counter >> 1 (the cosine output for even counters, the sine output for
    odd ones), with ln, sin and cos by arithmetic (``_ln_uniform``, ``sincos_turn``), so that
    loops of draws vectorise."""
    return normal_bits(key_bits(key), counter)


def draw_key(rng: np.random.Generator) -> int:
    """A fresh kernel key from a seeded numpy generator: the top 53 bits of its next 64-bit
    output, the value (and generator state) that ``rng.integers(0, 2**53)`` gives (numpy's
    multiply-shift bound of a 64-bit draw to a range 2^53 is that shift, and never rejects),
    at a fifth of that call's cost."""
    return int(rng.bit_generator.random_raw()) >> 11

