"""numpy's PCG64 generator stepped in compiled code, on a packed copy of its state.

A row of six uint64 holds what ``np.random.PCG64().state`` holds: the 128-bit LCG state and
increment in 64-bit halves, ``has_uint32`` and ``uinteger`` (the buffered upper half of a
64-bit output, which numpy's 32-bit draws use). The draws below give the values, and leave the
row in the state, that numpy's ``Generator`` methods of the same names give and leave (PCG64
XSL-RR 128/64, O'Neill 2014; numpy's ``random/src/pcg64`` and ``distributions``), so that a
loop over many envs' generators runs without Python. Tests compare them with numpy's own
calls."""

from __future__ import annotations

import numpy as np
from numba import njit, uint32, uint64

_M32 = uint64(0xFFFFFFFF)
_S32 = uint64(32)
_MUL_HI = uint64(0x2360ED051FC65DA4)  # numpy's PCG_DEFAULT_MULTIPLIER_128, upper and lower half
_MUL_LO = uint64(0x4385DF649FCCF645)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


def pack_state(gen: np.random.Generator) -> tuple[int, int, int, int, int, int]:
    """The packed row of a PCG64 generator's state."""
    st = gen.bit_generator.state
    s, inc = st["state"]["state"], st["state"]["inc"]
    m = (1 << 64) - 1
    return s >> 64, s & m, inc >> 64, inc & m, st["has_uint32"], st["uinteger"]


def unpack_state(row: list[int], gen: np.random.Generator) -> np.random.Generator:
    """``gen`` (a PCG64 generator) set to the packed state ``row`` (six ints: a packed array's
    row through ``tolist``)."""
    a, b, c, d, e, f = row
    gen.bit_generator.state = {"bit_generator": "PCG64", "state": {"state": (a << 64) | b, "inc": (c << 64) | d},
                               "has_uint32": e, "uinteger": f}
    return gen


@njit(cache=True, inline="always")
def _mul_wide(a, b):
    """The 128-bit product of two uint64, as (high, low) halves."""
    a0, a1 = a & _M32, a >> _S32
    b0, b1 = b & _M32, b >> _S32
    p00, p01, p10 = a0 * b0, a0 * b1, a1 * b0
    mid = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
    return a1 * b1 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32), (p00 & _M32) | (mid << _S32)


@njit(cache=True)
def next_uint64(S, i):
    """The next 64-bit output of the generator in row i of S: the LCG stepped (state * mult +
    inc, mod 2^128), then the XSL-RR output of the new state."""
    sh, sl = S[i, 0], S[i, 1]
    h, l = _mul_wide(sl, _MUL_LO)
    h = h + sh * _MUL_LO + sl * _MUL_HI
    lo = l + S[i, 3]
    h = h + S[i, 2] + (uint64(1) if lo < l else uint64(0))
    S[i, 0], S[i, 1] = h, lo
    x = h ^ lo
    r = h >> uint64(58)
    return (x >> r) | (x << ((uint64(64) - r) & uint64(63)))


@njit(cache=True)
def next_uint32(S, i):
    """numpy's 32-bit draw: the buffered upper half of the last 64-bit output, else the lower
    half of a new one (whose upper half is buffered)."""
    if S[i, 4] != 0:
        S[i, 4] = uint64(0)
        return uint32(S[i, 5])
    x = next_uint64(S, i)
    S[i, 4] = uint64(1)
    S[i, 5] = x >> _S32
    return uint32(x & _M32)


@njit(cache=True)
def random(S, i):
    """``Generator.random()``: (next 64-bit output >> 11) 2^-53."""
    return float(next_uint64(S, i) >> uint64(11)) * _INV53


@njit(cache=True)
def integers(S, i, n):
    """``Generator.integers(n)`` for 1 <= n <= 2^32: Lemire's bounded draw on 32-bit outputs,
    as numpy's ``buffered_bounded_lemire_uint32`` forms it."""
    if n == 1:
        return 0
    rng = uint32(n - 1)
    excl = uint64(rng) + uint64(1)
    m = uint64(next_uint32(S, i)) * excl
    left = m & _M32
    if left < excl:
        threshold = (uint64(0xFFFFFFFF) - uint64(rng)) % excl
        while left < threshold:
            m = uint64(next_uint32(S, i)) * excl
            left = m & _M32
    return int(m >> _S32)


@njit(cache=True)
def draw_key(S, i):
    """``_rng.draw_key``: the top 53 bits of the next 64-bit output, as a float64."""
    return float(next_uint64(S, i) >> uint64(11))
