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
def _component(R, o, t, zr0, a, gw, e, t_seg):
    """(r, r') of the component at offset o (components are read in place: no slicing)."""
    code = int(R[o])
    if code == NONE:
        return 0.0, 0.0
    elif code == paper.SINE:
        return paper.sine(R, o, t)
    elif code == paper.STEP:
        return paper.step(R, o, t)
    elif code == paper.UNIFORM_NOISE:
        return paper.sampled_noise(R, o, t, t_seg, False)
    elif code == paper.GAUSS_NOISE:
        return paper.sampled_noise(R, o, t, t_seg, True)
    elif code == iso8608.ISO_SINUSOIDS:
        return iso8608.sinusoids(R, o, t)
    elif code == iso8608.ISO_FILTERED:
        return iso8608.filtered(zr0, a, gw, e)
    return obstacles.haversine(R, o, t)


@njit(cache=True, inline="always")
def road_eval(R, t, zr0, a, gw, e, t_seg):
    """(r, r') at time t, tau seconds into a sub-step whose filter state started at zr0, with
    e = exp(-a tau) and filter input gw (see ``filter_gains``); ``t_seg`` (the sub-step's
    middle) picks the segment of piecewise-linear components."""
    r1, d1 = _component(R, 0, t, zr0, a, gw, e, t_seg)
    r2, d2 = _component(R, COMPONENT, t, zr0, a, gw, e, t_seg)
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
def filter_gains(R):
    """(a, g) of the road's shaping filter, or (1, 0) when the road has no filter."""
    i = filter_index(R)
    if i < 0:
        return 1.0, 0.0
    return iso8608.filter_gains(R, i)


@njit(cache=True, inline="always")
def filter_input(R, g, k, inv_sqrt_h):
    """g w_k, the filter input over sub-step k (0 without a filter)."""
    i = filter_index(R)
    if i < 0:
        return 0.0
    return g * iso8608.filter_noise(R, i, k) * inv_sqrt_h


@njit(cache=True, inline="always")
def initial_filter_state(R):
    i = filter_index(R)
    if i < 0:
        return 0.0
    return iso8608.filter_initial(R, i)
