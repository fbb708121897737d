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
from numba import njit, uint64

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


@njit(cache=True, inline="always")
def mix(key: float, counter: int) -> uint64:
    """SplitMix64 output for (key, counter); ``key`` is a float64 holding an integer < 2**53."""
    z = uint64(np.int64(key)) + (uint64(counter) + uint64(1)) * _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def uniform(key: float, counter: int) -> float:
    """Uniform draw in (0, 1]."""
    return (float(mix(key, counter) >> _S11) + 1.0) * _INV53


@njit(cache=True, inline="always")
def normal(key: float, counter: int) -> float:
    """Standard normal draw (Box-Muller on counters 2c and 2c+1)."""
    u1 = uniform(key, 2 * counter)
    u2 = uniform(key, 2 * counter + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def draw_key(rng: np.random.Generator) -> int:
    """A fresh kernel key from a seeded numpy generator."""
    return int(rng.integers(0, KEY_LIMIT))
