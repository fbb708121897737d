"""Compiled road evaluation: a road row holds two components of ``COMPONENT`` floats each
([code, p1, ...]); r(t) is their sum. At most one component may be a filtered-noise road (it
owns the one road-filter state).

The dispatch over the component kinds is derived from ``registry.COMPONENTS``: chains of
``numba.extending.overload`` s resolved while numba types a call, one branch per registered kind.
An unknown code evaluates to NaN (the Python side refuses one first: ``Batch.set_spec`` checks
every spec row with ``registry.check_row``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64, uintp
from numba.extending import overload

from .. import _rng
from .._overload import literal
from . import iso8608, paper
from .registry import COMPONENTS, FILTERED, NONE
from .stages import add, fill_with

COMPONENT = 8
ROAD_WIDTH = 2 * COMPONENT
_GOLDEN = _rng.GOLDEN


def _evaluate_from(code, start, R, o, t, t_seg):
    raise NotImplementedError("compiled code only")


def _fill_from(code, start, R, o, k, h, n_sub, out, col, stride):
    raise NotImplementedError("compiled code only")


def _window_from(code, start, R, o):
    raise NotImplementedError("compiled code only")


@njit(cache=True, inline="always")
def _nan_road(R, o, t, t_seg):
    return np.nan, np.nan


# (the chains are not inlined by numba: nested inlining trips its IR checks on the kinds'
# branches and grows LLVM's block names past their limit; LLVM inlines them)
@overload(_evaluate_from, prefer_literal=True)
def _evaluate_chain(code, start, R, o, t, t_seg):
    i = literal(start, "the chain's start")
    while i < len(COMPONENTS) and COMPONENTS[i].evaluate is None:
        i += 1
    if i == len(COMPONENTS):
        return lambda code, start, R, o, t, t_seg: (np.nan, np.nan)
    f, c, nxt = COMPONENTS[i].evaluate, 1 + i, i + 1

    def impl(code, start, R, o, t, t_seg):
        if code == c:
            return f(R, o, t, t_seg)
        return _evaluate_from(code, nxt, R, o, t, t_seg)

    return impl


@overload(_fill_from, prefer_literal=True)
def _fill_chain(code, start, R, o, k, h, n_sub, out, col, stride):
    i = literal(start, "the chain's start")
    while i < len(COMPONENTS) and COMPONENTS[i].evaluate is None:
        i += 1
    if i == len(COMPONENTS):
        def unknown(code, start, R, o, k, h, n_sub, out, col, stride):
            fill_with(_nan_road, R, o, k, h, n_sub, out, col, stride)

        return unknown
    kind, c, nxt = COMPONENTS[i], 1 + i, i + 1
    if kind.fill is not None:
        f = kind.fill

        def impl(code, start, R, o, k, h, n_sub, out, col, stride):
            if code == c:
                f(R, o, k, h, n_sub, out, col, stride)
            else:
                _fill_from(code, nxt, R, o, k, h, n_sub, out, col, stride)

        return impl
    ev = kind.evaluate

    def impl_eval(code, start, R, o, k, h, n_sub, out, col, stride):
        if code == c:
            fill_with(ev, R, o, k, h, n_sub, out, col, stride)
        else:
            _fill_from(code, nxt, R, o, k, h, n_sub, out, col, stride)

    return impl_eval


@overload(_window_from, prefer_literal=True)
def _window_chain(code, start, R, o):
    i = literal(start, "the chain's start")
    while i < len(COMPONENTS) and COMPONENTS[i].window is None:
        i += 1
    if i == len(COMPONENTS):
        return lambda code, start, R, o: (-math.inf, math.inf)
    g, c, nxt = COMPONENTS[i].window, 1 + i, i + 1

    def impl(code, start, R, o):
        if code == c:
            return g(R, o)
        return _window_from(code, nxt, R, o)

    return impl


@njit(cache=True)
def _component(R, o, t, zr0, a, gw, e, t_seg):
    """(r, r') of the component at offset o (components are read in place: no slicing). A
    function of its own, not inlined: ``road_eval`` serves the per-episode paths only (reset,
    the signals of a diverged env, ``road_profile``), and an inlined dispatch over every road
    kind would be typed again at each of its call sites (a longer cold compile)."""
    code = int(R[o])
    if code == NONE:
        return 0.0, 0.0
    if code == FILTERED:
        return iso8608.filtered(zr0, a, gw, e)
    return _evaluate_from(code, 0, R, o, t, t_seg)


@njit(cache=True, inline="always")
def _fill_filtered(R, o, zr, h, n_sub, out, col, stride, noise, ncol):
    a, g = iso8608.filter_gains(R, o)
    e_half = math.exp(-a * 0.5 * h)
    e_full = e_half * e_half
    inv_sqrt_h = 1.0 / math.sqrt(h)
    for j in range(n_sub):
        gw = g * noise[j * stride + ncol] * inv_sqrt_h
        b = 6 * j * stride + col
        r0, d0, r1, d1, zr, d2 = iso8608.filtered_substep(zr, a, gw, e_half, e_full)
        add(out, b, stride, r0, d0)
        add(out, b + 2 * stride, stride, r1, d1)
        add(out, b + 4 * stride, stride, zr, d2)
    return zr


#: rows of the block passes' scratch (``fill_sines``, ``fill_sampled_block``)
PASS_ROWS = 14


@njit(cache=True, inline="always")
def _add_staged(S, s, n, out, b, stride, cols):
    """A sub-step's six values staged in rows 8-13 of the block passes' scratch S (column q for
    the q-th of n components) added to column cols[q] of ``out`` at rows b + c stride."""
    for q in range(n):
        col = cols[q]
        for c in range(6):
            out[uintp(b + c * stride + col)] += S[uintp((8 + c) * s + q)]


@njit(cache=True, error_model="numpy")
def fill_sines(S, s, n, h, n_sub, out, stride, cols):
    """``paper.fill_sine`` of n sines at once, the same values: sine q's amplitude, frequency,
    phase and start time in column q of rows 0-3 of the scratch S (PASS_ROWS rows at a stride
    of s >= n), its values added to column cols[q] of ``out`` (rows 6 j + c at a stride of
    ``stride``, as ``fill_at``). The rotations run in SIMD loops over the sines (4 chains per
    vector instead of one per env), each sub-step's six values staged in rows 8-13 of S; then
    added to the sines' columns one sine at a time."""
    for q in range(n):
        amp = S[uintp(q)]
        f, phase, t = S[uintp(s + q)], S[uintp(2 * s + q)], S[uintp(3 * s + q)]
        aw, sn, cs, ms, mc, fs, fc = paper.sine_start(amp, f, phase, t, h)
        S[uintp(s + q)] = aw
        S[uintp(2 * s + q)] = sn
        S[uintp(3 * s + q)] = cs
        S[uintp(4 * s + q)] = ms
        S[uintp(5 * s + q)] = mc
        S[uintp(6 * s + q)] = fs
        S[uintp(7 * s + q)] = fc
    for j in range(n_sub):
        for q in range(n):
            amp = S[uintp(q)]
            aw = S[uintp(s + q)]
            sn = S[uintp(2 * s + q)]
            cs = S[uintp(3 * s + q)]
            ms = S[uintp(4 * s + q)]
            mc = S[uintp(5 * s + q)]
            fs = S[uintp(6 * s + q)]
            fc = S[uintp(7 * s + q)]
            S[uintp(8 * s + q)] = amp * sn
            S[uintp(9 * s + q)] = aw * cs
            S[uintp(10 * s + q)] = amp * ms
            S[uintp(11 * s + q)] = aw * mc
            sn, cs = paper.rotate(sn, cs, fs, fc)
            S[uintp(12 * s + q)] = amp * sn
            S[uintp(13 * s + q)] = aw * cs
            ms, mc = paper.rotate(ms, mc, fs, fc)
            S[uintp(2 * s + q)] = sn
            S[uintp(3 * s + q)] = cs
            S[uintp(4 * s + q)] = ms
            S[uintp(5 * s + q)] = mc
        _add_staged(S, s, n, out, 6 * j * stride, stride, cols)


@njit(cache=True, inline="always")
def sampled_spans_two(R, o, k, h, n_sub):
    """Whether the sub-steps k .. k + n_sub - 1 of the sampled-noise component at R[o:] lie in
    at most two interpolation segments (``fill_sampled_block`` takes those; ``fill_at`` the
    others) and the first one's index: (ok, s)."""
    inv_T = 1.0 / R[o + 2]
    hh = 0.5 * h
    s_a = paper.segment(k * h + hh, inv_T)
    s_b = paper.segment((k + n_sub - 1) * h + hh, inv_T)
    return s_b - s_a <= 1, s_a


@njit(cache=True, error_model="numpy")
def fill_sampled_block(S, s, n, n_gauss, Z, h, n_sub, out, stride, cols):
    """``paper.fill_sampled`` of n sampled-noise components at once, the same values, for components
    whose sub-steps lie in at most two segments (``sampled_spans_two``): component q's scale,
    1 / sample_time, first sub-step k (a float) and first segment s_a in column q of rows 0-3 of
    the scratch S (PASS_ROWS rows at a stride of s >= n), the Gaussian ones first (q <
    n_gauss), and in Z[q] (uint64) SplitMix64's state of its seed at counter s_a, or for a
    Gaussian one at the even counter 2 floor(s_a / 2) (``_rng.weyl``). Its three samples
    s_a .. s_a + 2 are drawn in SIMD loops (the Gaussian ones as the outputs of two Box-Muller
    pairs, ``_rng.normal_pair_weyl``: the values ``paper.sample`` draws one at a time), each
    sub-step's six values staged in rows 8-13 by SIMD loops and added to column cols[q] of
    ``out`` one component at a time (``fill_sines``)."""
    g1 = _GOLDEN
    g2 = _GOLDEN + _GOLDEN
    for q in range(n_gauss):
        z = Z[uintp(q)]
        z0, z1 = _rng.normal_pair_weyl(z)
        z2, z3 = _rng.normal_pair_weyl(z + g2)
        odd = S[uintp(3 * s + q)] - 2.0 * np.floor(0.5 * S[uintp(3 * s + q)]) != 0.0
        scale = S[uintp(q)]
        S[uintp(4 * s + q)] = scale * (z1 if odd else z0)
        S[uintp(5 * s + q)] = scale * (z2 if odd else z1)
        S[uintp(6 * s + q)] = scale * (z3 if odd else z2)
    for q in range(n_gauss, n):
        z = Z[uintp(q)]
        scale = S[uintp(q)]
        S[uintp(4 * s + q)] = scale * (_rng.uniform_of(_rng.finalize(z)) - 0.5)
        S[uintp(5 * s + q)] = scale * (_rng.uniform_of(_rng.finalize(z + g1)) - 0.5)
        S[uintp(6 * s + q)] = scale * (_rng.uniform_of(_rng.finalize(z + g2)) - 0.5)
    hh = 0.5 * h
    for j in range(n_sub):
        for q in range(n):
            inv_T = S[uintp(s + q)]
            t = (S[uintp(2 * s + q)] + j) * h
            tm = t + hh
            seg = np.floor(tm * inv_T)
            # (all three samples loaded, then selected: loads under the condition kept the loop scalar)
            v0 = S[uintp(4 * s + q)]
            v1 = S[uintp(5 * s + q)]
            v2 = S[uintp(6 * s + q)]
            first = seg == S[uintp(3 * s + q)]
            a = v0 if first else v1
            b = v1 if first else v2
            r, dr = paper.interpolate(a, b, inv_T, seg, t)
            S[uintp(8 * s + q)] = r
            S[uintp(9 * s + q)] = dr
            r, dr = paper.interpolate(a, b, inv_T, seg, tm)
            S[uintp(10 * s + q)] = r
            S[uintp(11 * s + q)] = dr
            r, dr = paper.interpolate(a, b, inv_T, seg, t + h)
            S[uintp(12 * s + q)] = r
            S[uintp(13 * s + q)] = dr
        _add_staged(S, s, n, out, 6 * j * stride, stride, cols)


@njit(cache=True)
def fill(R, k, zr, h, n_sub, out, col, stride, noise, ncol):
    """``fill_at`` of the road row R."""
    return fill_at(R, 0, k, zr, h, n_sub, out, col, stride, noise, ncol, False)


@njit(cache=True)
def fill_window(R):
    """(t_lo, t_hi): ``fill_at(R, 0, k, ., h, n_sub, ..., skip_filtered=True)`` adds nothing
    unless the sub-steps' span [k h, (k + n_sub) h] ends after t_lo and starts before t_hi. The
    hull of the components' windows: none for none and a filtered noise, all times for the
    kinds without a ``window``, the kind's ``window`` for the others (an obstacle's
    ``obstacles.active_window``, whose own test ``fill_at`` still makes). Computed once per
    episode (``kernel.init_row``), so that the step picks the envs to fill without reading their
    road rows."""
    t_lo = math.inf
    t_hi = -math.inf
    for o in (0, COMPONENT):
        code = int(R[o])
        if code == NONE or code == FILTERED:
            continue
        lo, hi = _window_from(code, 0, R, o)
        t_lo = min(t_lo, lo)
        t_hi = max(t_hi, hi)
    return t_lo, t_hi


@njit(cache=True, inline="always")
def fill_at(R, base, k, zr, h, n_sub, out, col, stride, noise, ncol, skip_filtered):
    """(r, r') of road row R at the start, middle and end of sub-steps k .. k + n_sub - 1 (the
    RK4 stage times), added to ``out[(6 j + c) stride + col]`` (which the caller zeroes: the
    kernel clears a block's buffer at once) for c = r(start), r'(start), r(mid), r'(mid),
    r(end), r'(end), for the road row at R[base:base + ROAD_WIDTH] (an offset rather than a
    slice: the kernel keeps a block's road rows in one array), given the road-filter state zr at
    sub-step k and the filter's
    draws ``noise[j stride + ncol] = filter_noise(R, ., k + j)`` (``fill_noise``); returns the
    filter state after them. The values ``road_eval`` gives at those times (the sine to 1e-15);
    each component's kind is dispatched once per call, not per evaluation. ``skip_filtered``
    leaves a filtered-noise component out (the kernel evaluates those for a block at once)."""
    for o in (base, base + COMPONENT):
        code = int(R[o])
        if code == NONE:
            continue
        elif code == FILTERED:
            if not skip_filtered:
                zr = _fill_filtered(R, o, zr, h, n_sub, out, col, stride, noise, ncol)
        else:
            _fill_from(code, 0, R, o, k, h, n_sub, out, col, stride)
    return zr


@njit(cache=True, inline="always")
def noise_key(R):
    """The key of the road's filter draws (0 without a filter: its draws are then unused)."""
    i = filter_index(R)
    if i < 0:
        return 0.0
    return iso8608.filter_key(R, i)


#: pairs per pass of ``fill_noise`` over one road's pairs (few roads): a constant trip count, so
#: that the loop compiles to one SIMD pass
NOISE_LANES = 8


@njit(cache=True, error_model="numpy")
def fill_noise(keys, ks, n, n_sub, noise, stride, T):
    """The filter draws of n roads for their next n_sub sub-steps: noise[j stride + i] =
    ``_rng.normal(keys[i], ks[i] + j)``, arithmetic only, so that it compiles to SIMD code
    (``_rng.normal``). When every ks[i] and n_sub are even, the draws of sub-steps j and j + 1
    are the two outputs of one Box-Muller pair (``_rng.normal_pair``): the same values at half
    the cost, drawn from the SplitMix64 state of each road's first counter plus a constant per
    sub-step (``_rng.weyl``). Then one loop over the roads per pair of sub-steps; for fewer roads
    than ``NOISE_LANES`` (the single env), one loop over ``NOISE_LANES`` pairs of a road at a
    time, through the scratch T (>= 2 NOISE_LANES floats): one SIMD pass for a control step of
    up to 16 sub-steps, instead of a scalar Box-Muller transform per pair (the same values).
    ``keys[:n]`` (float64) is overwritten with the keys' integers (``_rng.key_bits``, converted
    once per key), or for pairs with those states (in place: no allocation per call)."""
    if T.shape[0] < 2 * NOISE_LANES:
        raise ValueError("fill_noise: the scratch T needs 2 NOISE_LANES floats")
    paired = n_sub % 2 == 0
    for i in range(n):
        if ks[i] % 2 != 0:
            paired = False
    kb = keys[:n].view(np.uint64)
    if paired:
        for i in range(n):
            kb[i] = _rng.weyl(_rng.key_bits(keys[i]), ks[i])
        if n < NOISE_LANES:
            n_pair = n_sub // 2
            for i in range(n):
                for p0 in range(0, n_pair, NOISE_LANES):
                    z = kb[i] + uint64(2 * p0) * _GOLDEN
                    for q in range(NOISE_LANES):  # (pairs past n_pair are drawn and not stored)
                        T[q], T[NOISE_LANES + q] = _rng.normal_pair_weyl(z + uint64(2 * q) * _GOLDEN)
                    for q in range(min(NOISE_LANES, n_pair - p0)):
                        j = 2 * (p0 + q)
                        noise[uintp(j * stride + i)] = T[q]
                        noise[uintp((j + 1) * stride + i)] = T[NOISE_LANES + q]
            return
        for j in range(0, n_sub, 2):
            step = uint64(j) * _GOLDEN
            for i in range(n):
                z0, z1 = _rng.normal_pair_weyl(kb[i] + step)
                noise[uintp(j * stride + i)] = z0
                noise[uintp((j + 1) * stride + i)] = z1
        return
    for i in range(n):
        kb[i] = _rng.key_bits(keys[i])
    for j in range(n_sub):
        for i in range(n):
            noise[uintp(j * stride + i)] = _rng.normal_bits(kb[i], ks[i] + j)


@njit(cache=True)
def road_eval(R, t, zr0, a, gw, e, t_seg):
    """(r, r') at time t, tau seconds into a sub-step whose filter state started at zr0, with
    e = exp(-a tau) and filter input gw (see ``filter_gains``); ``t_seg`` (the sub-step's
    middle) picks the segment of piecewise-linear components."""
    # offsets computed at run time: numba compiles a call with a literal int argument once per
    # value, and these two calls share one compilation
    r1, d1 = _component(R, 0 * COMPONENT, t, zr0, a, gw, e, t_seg)
    r2, d2 = _component(R, 1 * COMPONENT, t, zr0, a, gw, e, t_seg)
    return r1 + r2, d1 + d2


@njit(cache=True, inline="always")
def filter_index(R, base=0):
    """Offset of the filtered-noise component in the road row at R[base:], or -1."""
    if int(R[base]) == FILTERED:
        return base
    if int(R[base + COMPONENT]) == FILTERED:
        return base + COMPONENT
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
