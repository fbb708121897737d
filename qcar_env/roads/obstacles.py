"""Discrete obstacles passed at constant speed: haversine bump, pothole, speed hump.

r(x) = (h/2)(1 - cos(2π (x - x0)/L)) for x0 <= x <= x0 + L, with x = V t (Cebon 1999; ISO
2631-5 uses the same shape for single shocks). A ``pothole`` is the same shape with negative
height; a ``speed_hump`` is the same shape over a typical hump length of 3.7 m. Defaults:
bump 80 mm x 0.6 m, pothole 60 mm x 0.6 m, speed hump 80 mm x 3.7 m.
"""

from __future__ import annotations

import math

from numba import njit

from .stages import fill_with


@njit(cache=True, inline="always")
def haversine(R, o, t):
    """(r, r'); R[o:] = [code, signed height, length, speed, position]."""
    x = R[o + 3] * t - R[o + 4]
    if x <= 0.0 or x >= R[o + 2]:
        return 0.0, 0.0
    k = 2.0 * math.pi / R[o + 2]
    return 0.5 * R[o + 1] * (1.0 - math.cos(k * x)), 0.5 * R[o + 1] * k * R[o + 3] * math.sin(k * x)


@njit(cache=True, inline="always")
def active_window(R, o):
    """(t_lo, t_hi) such that ``zero_between(R, o, t0, t1)`` holds for every [t0, t1] with
    t1 <= t_lo or t0 >= t_hi: the car's times at the obstacle's start and end, x0/V and
    (x0 + L)/V, widened by 1e-9 (|x0/V| + |(x0 + L)/V| + 1), far more than their rounding
    (all times without a positive finite speed)."""
    v = R[o + 3]
    if not (v > 0.0 and v < math.inf):
        return -math.inf, math.inf
    t_lo = R[o + 4] / v
    t_hi = (R[o + 4] + R[o + 2]) / v
    pad = 1e-9 * (abs(t_lo) + abs(t_hi) + 1.0)
    return t_lo - pad, t_hi + pad


@njit(cache=True, inline="always")
def zero_between(R, o, t0, t1):
    """Whether ``haversine`` is (0, 0) at every time in [t0, t1]: the car is before the obstacle
    at t1 or past it at t0 (x = V t - x0 is non-decreasing in t, also in floating point). Both
    comparisons are evaluated (``|``, no branch)."""
    return (R[o + 3] * t1 - R[o + 4] <= 0.0) | (R[o + 3] * t0 - R[o + 4] >= R[o + 2])


# ---- the registry's interface (``registry.COMPONENTS``)
@njit(cache=True, inline="always")
def haversine_at(R, o, t, t_seg):
    return haversine(R, o, t)


@njit(cache=True, inline="always")
def fill_haversine(R, o, k, h, n_sub, out, col, stride):
    """``haversine`` at the stage times of sub-steps k .. k + n_sub - 1, nothing where it is zero
    throughout."""
    if not zero_between(R, o, k * h, (k + n_sub - 1) * h + h):
        fill_with(haversine_at, R, o, k, h, n_sub, out, col, stride)
