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

_GOLDEN = uint64(0x9E3779B97F4A7C15)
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
def mix_bits(k: uint64, counter: int) -> uint64:
    """SplitMix64 output for (key integer k, counter)."""
    z = k + (uint64(counter) + uint64(1)) * _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def mix(key: float, counter: int) -> uint64:
    """SplitMix64 output for (key, counter); ``key`` is a float64 holding an integer < 2**53."""
    return mix_bits(key_bits(key), counter)


@njit(cache=True, inline="always")
def uniform_bits(k: uint64, counter: int) -> float:
    """``uniform`` of the key integer k."""
    return (_exact_float(mix_bits(k, counter) >> _S11) + 1.0) * _INV53


@njit(cache=True, inline="always")
def uniform(key: float, counter: int) -> float:
    """Uniform draw in (0, 1]: (float(mix >> 11) + 1) 2^-53."""
    return uniform_bits(key_bits(key), counter)


_ONE = uint64(1)
_SQRT2 = math.sqrt(2.0)
_LN2 = math.log(2.0)
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _ln_uniform_bits(k: uint64, counter: int) -> float:
    """``_ln_uniform`` of the key integer k."""
    q = (mix_bits(k, counter) >> _S11) + _ONE  # 1 <= q <= 2**53
    b = _bits(_exact_float(q))
    y = _from_bits((b & _MANTISSA) | _ONE_BITS)  # q 2^-e in [1, 2), e = floor(log2 q)
    ef = _small_float(b >> _S52) - 1076.0  # e - 53: the biased exponent less 1023 + 53
    if y > _SQRT2:
        y = 0.5 * y
        ef += 1.0
    sv = (y - 1.0) / (y + 1.0)
    z = sv * sv
    p = 1.0 / 21.0
    p = p * z + 1.0 / 19.0
    p = p * z + 1.0 / 17.0
    p = p * z + 1.0 / 15.0
    p = p * z + 1.0 / 13.0
    p = p * z + 1.0 / 11.0
    p = p * z + 1.0 / 9.0
    p = p * z + 1.0 / 7.0
    p = p * z + 1.0 / 5.0
    p = p * z + 1.0 / 3.0
    p = p * z + 1.0
    return 2.0 * sv * p + ef * _LN2


@njit(cache=True, inline="always")
def _ln_uniform(key: float, counter: int) -> float:
    """ln of ``uniform(key, counter)``, by arithmetic only (so that a loop of draws compiles to
    SIMD code): u = q 2^-53 with the integer q = y 2^e, y in [1, 2) (the exponent and mantissa
    of float(q), exact, read from its bits); ln y = 2 atanh(s), s = (y - 1)/(y + 1),
    |s| <= 0.172 after folding y into [1/sqrt 2, sqrt 2), summed to s^21 (truncation < 1e-19).
    Within 2 ulp of math.log."""
    return _ln_uniform_bits(key_bits(key), counter)


@njit(cache=True, inline="always")
def _sincos_turn(v: float) -> tuple[float, float]:
    """(sin 2πv, cos 2πv) by arithmetic only: v = q/4 + r with |r| <= 1/8, Taylor series of
    sin and cos at φ = 2πr to φ^17 and φ^18 (truncation < 1e-19), then the quadrant q."""
    q = np.floor(4.0 * v + 0.5)  # (a float: math.floor gives an integer, converted back and forth)
    phi = _TWO_PI * (v - 0.25 * q)
    z = phi * phi
    sp = 1.0 / 355687428096000.0
    sp = sp * z - 1.0 / 1307674368000.0
    sp = sp * z + 1.0 / 6227020800.0
    sp = sp * z - 1.0 / 39916800.0
    sp = sp * z + 1.0 / 362880.0
    sp = sp * z - 1.0 / 5040.0
    sp = sp * z + 1.0 / 120.0
    sp = sp * z - 1.0 / 6.0
    sn = phi + phi * z * sp
    cp = 1.0 / 6402373705728000.0
    cp = cp * z - 1.0 / 20922789888000.0
    cp = cp * z + 1.0 / 87178291200.0
    cp = cp * z - 1.0 / 479001600.0
    cp = cp * z + 1.0 / 3628800.0
    cp = cp * z - 1.0 / 40320.0
    cp = cp * z + 1.0 / 720.0
    cp = cp * z - 1.0 / 24.0
    cp = cp * z + 0.5
    cs = 1.0 - z * cp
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
    rad = math.sqrt(-2.0 * _ln_uniform_bits(k, counter))
    sn, cs = _sincos_turn(uniform_bits(k, counter + 1))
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
    odd ones), with ln, sin and cos by arithmetic (``_ln_uniform``, ``_sincos_turn``), so that
    loops of draws vectorise."""
    return normal_bits(key_bits(key), counter)


def draw_key(rng: np.random.Generator) -> int:
    """A fresh kernel key from a seeded numpy generator: the top 53 bits of its next 64-bit
    output, the value (and generator state) that ``rng.integers(0, 2**53)`` gives (numpy's
    multiply-shift bound of a 64-bit draw to a range 2^53 is that shift, and never rejects),
    at a fifth of that call's cost."""
    return int(rng.bit_generator.random_raw()) >> 11
