"""The road inside a step: each block's road buffer, (r, r') at the RK4 stage times of every
sub-step (``RB``, RB_ROWS rows per sub-step), from the envs' road rows (``roads.core``), and the
road profile as the kernel sees it."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uintp

from .. import _rng
from ..roads import iso8608
from ..roads.core import fill_at, fill_noise, fill_sampled_block, fill_sines, filter_gains, filter_input
from ..roads.core import initial_filter_state, road_eval, sampled_spans_two
from ..roads.registry import CODES
from .layout import *  # noqa: F403  (the row constants)

#: the road component kinds with block passes of their own (``road_buffer``)
_ROAD_SINE, _ROAD_GAUSS, _ROAD_UNIFORM = CODES["sine"], CODES["gauss_noise"], CODES["uniform_noise"]


@njit(cache=True, inline="always")
def road_buffer(Wf, n, b0, nb, n_sub, h, s):
    """The road buffer s.RB of envs b0 .. b0 + nb - 1 of a batch of n (``Wf``: its W, flat) for
    the control step that starts at their sub-step counters s.K0 (``blocks.Scratch``). The
    road-filter draws of the envs whose road has a filter (their keys KEY and counters KF, the
    draws of env ii in column NC[ii] of NZ); FILL lists the envs whose road has a component to
    fill per env in this step (by the road digest's window), and RR receives their road rows,
    one after the other (the m-th's at RR[m ROAD_WIDTH:]): the other envs' road rows are not
    read. Their sines and their sampled noise over at most two segments go through SIMD passes
    over the block (``roads.core.fill_sines``, ``fill_sampled_block``, with the scratch SB: the
    block's OB, which only ``blocks.end_block`` uses), the other components through ``fill_at``
    per env."""
    X, RB, RR, K0, KF, NC, NZ, KEY, SB = s.X, s.RB, s.RR, s.K0, s.KF, s.NC, s.NZ, s.KEY, s.OB
    FILL, PASS, Z = s.FILL, s.PASS, s.SM
    # the filtered-noise components: draws of the envs that have one (column NC[ii] of NZ; the
    # others read a column of zeros), then their (r, r') for every env in one SIMD pass, which
    # also initialises the road buffer (a = 1, g = 0 give exact zeros, and keep z_r = 0); a
    # block without a filter only zeroes its buffer. Then the other components
    o_key = (O_DIGEST + D_FKEY) * n + b0
    nf = 0
    for ii in range(nb):
        NC[ii] = -1
        key = Wf[uintp(o_key + ii)]
        if key >= 0.0:
            KEY[nf] = key
            KF[nf] = K0[ii]
            NC[ii] = nf
            nf += 1
    if nf == 0:
        for r in range(RB_ROWS * n_sub):
            for ii in range(nb):
                RB[slot(r, ii)] = 0.0
    else:
        fill_noise(KEY, KF, nf, n_sub, NZ, NZ_STRIDE, SB)  # (SB: its scratch, for few envs)
        for j in range(n_sub):
            NZ[j * NZ_STRIDE + nf] = 0.0
        for ii in range(nb):
            if NC[ii] < 0:
                NC[ii] = nf
        _stage_draws(RB, NZ, NC, nb, n_sub)
        _road_filtered(X, RB, nb, n_sub, 1.0 / math.sqrt(h))
    # (the envs with a component to fill listed first, in FILL, without branches: a block's envs
    # have mixed road kinds, and a branch per env on whether it needs the fill mispredicted;
    # then their road rows gathered, and filled)
    o_lo = (O_DIGEST + D_TLO) * n + b0
    o_hi = (O_DIGEST + D_THI) * n + b0
    span = n_sub * h
    n_fill = 0
    for ii in range(nb):
        t0 = K0[ii] * h
        FILL[n_fill] = ii
        n_fill += 1 if (t0 + span > Wf[uintp(o_lo + ii)]) & (t0 < Wf[uintp(o_hi + ii)]) else 0
    for p in range(ROAD_WIDTH):
        o_p = (O_ROAD + p) * n + b0
        for m in range(n_fill):
            RR[uintp(m * ROAD_WIDTH + p)] = Wf[uintp(o_p + FILL[m])]
    # the sines of those rows in SIMD passes (``fill_sines``, the values ``fill_at`` gives):
    # their parameters into the scratch SB, their envs into PASS, their component's code in RR
    # set to none, so that ``fill_at`` passes over them
    ns = 0
    for m in range(n_fill):
        for o in (0, COMPONENT):
            c = uintp(m * ROAD_WIDTH + o)
            if int(RR[c]) == _ROAD_SINE and ns < BLOCK:
                ii = FILL[m]
                SB[ns] = RR[c + 1]
                SB[ROW + ns] = RR[c + 2]
                SB[2 * ROW + ns] = RR[c + 3]
                SB[3 * ROW + ns] = K0[ii] * h
                PASS[ns] = ii
                RR[c] = 0.0
                ns += 1
    if ns > 0:
        fill_sines(SB, ROW, ns, h, n_sub, RB, ROW, PASS)
    # likewise the sampled-noise components over at most two segments in this step
    # (``fill_sampled_block``): the Gaussian ones first, their SplitMix64 states into SM
    nq = 0
    ng = 0
    for code in (_ROAD_GAUSS, _ROAD_UNIFORM):
        for m in range(n_fill):
            for o in (0, COMPONENT):
                c = m * ROAD_WIDTH + o
                if int(RR[c]) == code and nq < BLOCK:
                    ii = FILL[m]
                    ok, s_a = sampled_spans_two(RR, c, K0[ii], h, n_sub)
                    if ok:
                        SB[nq] = RR[c + 1]
                        SB[ROW + nq] = 1.0 / RR[c + 2]
                        SB[2 * ROW + nq] = float(K0[ii])
                        SB[3 * ROW + nq] = s_a
                        counter = 2 * (s_a >> 1) if code == _ROAD_GAUSS else s_a
                        Z[nq] = _rng.weyl(_rng.key_bits(RR[c + 3]), counter)
                        PASS[nq] = ii
                        RR[c] = 0.0
                        nq += 1
        if code == _ROAD_GAUSS:
            ng = nq
    if nq > 0:
        fill_sampled_block(SB, ROW, nq, ng, Z, h, n_sub, RB, ROW, PASS)
    for m in range(n_fill):
        ii = FILL[m]
        fill_at(RR, m * ROAD_WIDTH, K0[ii], 0.0, h, n_sub, RB, ii, ROW, NZ, 0, True)

@njit(cache=True, inline="always")
def _stage_draws(RB, NZ, NC, nb, n_sub):
    """Each env's filter draw of sub-step j (column NC[ii] of NZ) into its own column of road
    buffer row RB_ROWS j + 5, where ``_road_filtered`` reads it in order: one indexed pass here
    instead of an indexed read in that loop, which would keep it from vectorising."""
    for j in range(n_sub):
        b = RB_ROWS * j + 5
        for ii in range(nb):
            RB[slot(b, ii)] = NZ[uintp(j * NZ_STRIDE + NC[ii])]


@njit(cache=True, inline="always")
def _road_filtered(X, RB, nb, n_sub, inv_sqrt_h):
    """(r, r') of the envs' filtered-noise road components at the RK4 stage times, written to
    the road buffer (``roads.core.fill_at`` for one env; envs without a filter get zeros), and
    the filter state advanced over the control step: one SIMD loop over the envs per sub-step.
    The draws are staged in row RB_ROWS j + 5 (``_stage_draws``), overwritten here by r'."""
    for j in range(n_sub):
        b = RB_ROWS * j
        for ii in range(nb):
            a = X[slot(X_FA, ii)]
            zr = X[slot(X_ZR, ii)]
            gw = X[slot(X_FG, ii)] * RB[slot(b + 5, ii)] * inv_sqrt_h
            r0, d0, r1, d1, zr, d2 = iso8608.filtered_substep(zr, a, gw, X[slot(X_FE1, ii)], X[slot(X_FE2, ii)])
            RB[slot(b, ii)] = r0
            RB[slot(b + 1, ii)] = d0
            RB[slot(b + 2, ii)] = r1
            RB[slot(b + 3, ii)] = d1
            RB[slot(b + 4, ii)] = zr
            RB[slot(b + 5, ii)] = d2
            X[slot(X_ZR, ii)] = zr


@njit(cache=True)
def road_profile(R, h, n, every=1):
    """(r, r') at the sub-step boundaries 0, every, 2 every, ... (n of them) of a road row, as
    the kernel sees it (the road filter runs through every sub-step in between)."""
    r = np.empty(n)
    dr = np.empty(n)
    zr = initial_filter_state(R)
    a, g = filter_gains(R)
    e_half = math.exp(-a * 0.5 * h)
    e_full = e_half * e_half  # exactly as roads.core.fill forms it
    inv_sqrt_h = 1.0 / math.sqrt(h)
    m = 0
    for k in range(n * every):
        gw = filter_input(R, g, k, inv_sqrt_h)
        if k % every == 0:
            r[m], dr[m] = road_eval(R, k * h, zr, a, gw, 1.0, (k + 0.5) * h)
            m += 1
        zr, _ = iso8608.filtered(zr, a, gw, e_full)
    return r, dr
