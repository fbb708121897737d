"""Compiled road evaluation: a road row holds two components of ``COMPONENT`` floats each
([code, p1, ...]); r(t) is their sum. At most one component may be a filtered-noise road (it
owns the one road-filter state)."""

from __future__ import annotations

from numba import njit

from . import iso8608, obstacles, paper

COMPONENT = 8
ROAD_WIDTH = 2 * COMPONENT
NONE = 0


@njit(cache=True, inline="always")
def _component(c, t, zr0, a, gw, tau, t_seg):
    code = int(c[0])
    if code == NONE:
        return 0.0, 0.0
    elif code == paper.SINE:
        return paper.sine(c, t)
    elif code == paper.STEP:
        return paper.step(c, t)
    elif code == paper.UNIFORM_NOISE:
        return paper.sampled_noise(c, t, t_seg, False)
    elif code == paper.GAUSS_NOISE:
        return paper.sampled_noise(c, t, t_seg, True)
    elif code == iso8608.ISO_SINUSOIDS:
        return iso8608.sinusoids(c, t)
    elif code == iso8608.ISO_FILTERED:
        return iso8608.filtered(zr0, a, gw, tau)
    return obstacles.haversine(c, t)


@njit(cache=True, inline="always")
def road_eval(R, t, zr0, a, gw, tau, t_seg):
    """(r, r') at time t, tau seconds into a sub-step whose filter state started at zr0;
    ``t_seg`` (the sub-step's middle) picks the segment of piecewise-linear components."""
    r1, d1 = _component(R[0:COMPONENT], t, zr0, a, gw, tau, t_seg)
    r2, d2 = _component(R[COMPONENT:ROAD_WIDTH], t, zr0, a, gw, tau, t_seg)
    return r1 + r2, d1 + d2


@njit(cache=True, inline="always")
def filter_index(R):
    """Offset of the filtered-noise component in R, or -1."""
    if int(R[0]) == iso8608.ISO_FILTERED:
        return 0
    if int(R[COMPONENT]) == iso8608.ISO_FILTERED:
        return COMPONENT
    return -1


@njit(cache=True, inline="always")
def substep_filter(R, k, h):
    """(a, g w_k) of the road filter for sub-step k, or (1, 0) when the road has no filter."""
    i = filter_index(R)
    if i < 0:
        return 1.0, 0.0
    return iso8608.filter_coefficients(R[i:i + COMPONENT], k, h)


@njit(cache=True, inline="always")
def initial_filter_state(R):
    i = filter_index(R)
    if i < 0:
        return 0.0
    return iso8608.filter_initial(R[i:i + COMPONENT])
