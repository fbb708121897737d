"""The block integrator: fixed-step RK4 at h = sim_dt over the sub-steps of a control step, for
the envs of a block held as rows of BLOCK values (the loop over envs innermost: SIMD code), the
commanded voltage held; the current driver u' = -eta (u - v) and the road are evaluated in
closed form at every stage; Spencer's stiff evolutionary variable by its exact map
(``dampers/spencer.py``)."""

from __future__ import annotations

import math

from numba import njit

from .._fma import fma
from ..dampers.core import GENERIC, specialised, stage_of
from .layout import *  # noqa: F403  (the row constants)
from .plant import damper_x, load_ratio, plant_rhs_stage, signals_at
from .wk import wk_coefficients, wk_push, wk_signals


@njit(cache=True, inline="always")
def plant_of(X, ii):
    b = X_P
    return (X[slot(b, ii)], X[slot(b + 1, ii)], X[slot(b + 2, ii)], X[slot(b + 3, ii)], X[slot(b + 4, ii)],
            X[slot(b + 5, ii)], X[slot(b + 6, ii)], X[slot(b + 7, ii)], X[slot(b + 8, ii)], X[slot(b + 9, ii)],
            X[slot(b + 10, ii)], X[slot(b + 11, ii)], X[slot(b + 12, ii)], X[slot(b + 13, ii)])


@njit(cache=True, inline="always")
def damper_of(X, ii, variant):
    b = X_D
    p = (X[slot(b, ii)], X[slot(b + 1, ii)], X[slot(b + 2, ii)], X[slot(b + 3, ii)], X[slot(b + 4, ii)], X[slot(b + 5, ii)],
         X[slot(b + 6, ii)], X[slot(b + 7, ii)], X[slot(b + 8, ii)], X[slot(b + 9, ii)], X[slot(b + 10, ii)],
         X[slot(b + 11, ii)], X[slot(b + 12, ii)], X[slot(b + 13, ii)])
    return specialised(variant, p)


@njit(cache=True, inline="always")
def _twice_added(s0, s1, s2, s3, k0, k1, k2, k3):
    """(s_i + 2 k_i): the running RK4 sums k1 + 2 k2 + 2 k3 + k4 of four quantities, after stage
    2 or 3 (``integrate``)."""
    return s0 + 2.0 * k0, s1 + 2.0 * k1, s2 + 2.0 * k2, s3 + 2.0 * k3


@njit(cache=True, inline="always")
def integrate(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC):
    """RK4 sub-steps j0 .. j1 - 1 of the control step for the nb envs of a block, the commanded
    voltage held; the road comes from the road buffer. The loop over envs is innermost and
    branch-light, so that it compiles to SIMD code. Accumulates z_s^2 and z_s''^2 at the
    sub-step ends; after the last sub-step also every signal (rows X_G). ``variant`` (the
    damper model's kernel variant, ``dampers.core``) is a compile-time constant of the caller, and so are
    ``lean``: the lean loop (``batch.lean``) leaves out the energy integrals (X_ER/EV/EM stay 0)
    and the plant's sprung wiring, end stops and lift-off (``plant_rhs_of(..., full=False)``);
    and ``uniform``: every env of the batch has the same plant and damper parameters
    (``batch.uniform``), read once from the block's first column (``begin_block`` copies only
    that one) instead of per env: values outside the loop, which take no vector loads and
    fewer registers (the same arithmetic, so the same values bit for bit); and ``wk``: the W_k
    filter of the body acceleration (coefficients ``WKC``, ``wk_coefficients``) fed the
    acceleration at the end of every sub-step (one more evaluation of the plant, the values the
    recorded signals have), with the sums of a_w^2 and of the squared tyre load ratio, and at the
    end of the step the W_k signals (rows X_G). The stage updates and
    sums are written-out fused multiply-adds (``_fma.fma``: one rounding, the same values in the
    SIMD body and the scalar remainder, in every loop form)."""
    hh = 0.5 * h
    w = h / 6.0
    PU = plant_of(X, 0)
    DU = damper_of(X, 0, variant)
    for j in range(j0, j1):
        m = RB_ROWS * j
        # z_s^2 and z_s''^2 are summed at the start of every sub-step but the first (the end's
        # terms follow the loop): times c = 0 or 1 rather than under a branch, whose store LLVM
        # makes a masked store (slow on AMD); with c = 1 the product is exact, the same sums
        c = 1.0 if j > 0 else 0.0
        for ii in range(nb):
            P = PU if uniform else plant_of(X, ii)
            D = DU if uniform else damper_of(X, ii, variant)
            zs, zu, dzs, dzu = X[slot(X_ZS, ii)], X[slot(X_ZU, ii)], X[slot(X_DZS, ii)], X[slot(X_DZU, ii)]
            s0, s1, u = X[slot(X_S0, ii)], X[slot(X_S1, ii)], X[slot(X_U, ii)]
            v_cmd, eh = X[slot(X_V, ii)], X[slot(X_EH, ii)]
            r0, dr0 = RB[slot(m, ii)], RB[slot(m + 1, ii)]
            r1, dr1 = RB[slot(m + 2, ii)], RB[slot(m + 3, ii)]
            r2, dr2 = RB[slot(m + 4, ii)], RB[slot(m + 5, ii)]
            # the current driver u' = -eta (u - v), exact at the stage times (eh = exp(-eta h/2))
            u1 = v_cmd + (u - v_cmd) * eh
            u2 = v_cmd + (u1 - v_cmd) * eh
            x0 = damper_x(P, zs, zu, not lean)
            # the four RK4 stages, written out; the weighted sums of the stage values
            # (k1 + 2 k2 + 2 k3 + k4) accumulated as each stage ends, in the order the written-out
            # sum adds them (the same values), so that a stage's values are dead after it
            a1s, a1u, q10, q11, _, _, p1r, p1v, p1m = plant_rhs_stage(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r0, dr0, 0.0, not lean)
            X[slot(X_Z2, ii)] = fma(zs, zs * c, X[slot(X_Z2, ii)])
            X[slot(X_A2, ii)] = fma(a1s, a1s * c, X[slot(X_A2, ii)])
            zs2 = fma(hh, dzs, zs)
            zu2 = fma(hh, dzu, zu)
            vs2 = fma(hh, a1s, dzs)
            vu2 = fma(hh, a1u, dzu)
            s02 = fma(hh, q10, s0)
            s12 = stage_of(variant, D, fma(hh, q11, s1), damper_x(P, zs2, zu2, not lean) - x0, hh * q10)
            sum_zs = dzs + 2.0 * vs2
            sum_zu = dzu + 2.0 * vu2
            a2s, a2u, q20, q21, _, _, p2r, p2v, p2m = plant_rhs_stage(variant, P, D, zs2, zu2, vs2, vu2, s02, s12, u1, r1, dr1, 0.0, not lean)
            sum_vs, sum_vu, sum_q0, sum_q1 = _twice_added(a1s, a1u, q10, q11, a2s, a2u, q20, q21)
            if not lean:
                sum_pr, sum_pv, sum_pm, _ = _twice_added(p1r, p1v, p1m, 0.0, p2r, p2v, p2m, 0.0)
            zs3 = fma(hh, vs2, zs)
            zu3 = fma(hh, vu2, zu)
            vs3 = fma(hh, a2s, dzs)
            vu3 = fma(hh, a2u, dzu)
            s03 = fma(hh, q20, s0)
            s13 = stage_of(variant, D, fma(hh, q21, s1), damper_x(P, zs3, zu3, not lean) - x0, hh * q20)
            sum_zs = sum_zs + 2.0 * vs3
            sum_zu = sum_zu + 2.0 * vu3
            a3s, a3u, q30, q31, _, _, p3r, p3v, p3m = plant_rhs_stage(variant, P, D, zs3, zu3, vs3, vu3, s03, s13, u1, r1, dr1, 0.0, not lean)
            sum_vs, sum_vu, sum_q0, sum_q1 = _twice_added(sum_vs, sum_vu, sum_q0, sum_q1, a3s, a3u, q30, q31)
            if not lean:
                sum_pr, sum_pv, sum_pm, _ = _twice_added(sum_pr, sum_pv, sum_pm, 0.0, p3r, p3v, p3m, 0.0)
            zs4 = fma(h, vs3, zs)
            zu4 = fma(h, vu3, zu)
            vs4 = fma(h, a3s, dzs)
            vu4 = fma(h, a3u, dzu)
            s04 = fma(h, q30, s0)
            s14 = stage_of(variant, D, fma(h, q31, s1), damper_x(P, zs4, zu4, not lean) - x0, h * q30)
            zs_n = fma(w, sum_zs + vs4, zs)
            zu_n = fma(w, sum_zu + vu4, zu)
            a4s, a4u, q40, q41, _, _, p4r, p4v, p4m = plant_rhs_stage(variant, P, D, zs4, zu4, vs4, vu4, s04, s14, u2, r2, dr2, 0.0, not lean)
            X[slot(X_ZS, ii)] = zs_n
            X[slot(X_ZU, ii)] = zu_n
            dzs_n = fma(w, sum_vs + a4s, dzs)
            dzu_n = fma(w, sum_vu + a4u, dzu)
            X[slot(X_DZS, ii)] = dzs_n
            X[slot(X_DZU, ii)] = dzu_n
            ds0 = w * (sum_q0 + q40)
            s1_n = stage_of(variant, D, fma(w, sum_q1 + q41, s1), damper_x(P, zs_n, zu_n, not lean) - x0, ds0)
            X[slot(X_S1, ii)] = s1_n
            X[slot(X_S0, ii)] = s0 + ds0
            if wk:
                ae, _, _, _, _, fte, _, _, _ = plant_rhs_stage(variant, P, D, zs_n, zu_n, dzs_n, dzu_n, s0 + ds0, s1_n,
                                                                 u2, r2, dr2, 0.0, not lean)
                aw = wk_push(WKC, X, X_WK * ROW + ii, ROW, ae)
                rho = load_ratio(P, fte)
                X[slot(X_AW, ii)] = aw
                X[slot(X_AW2, ii)] = fma(aw, aw, X[slot(X_AW2, ii)])
                X[slot(X_FT2, ii)] = fma(rho, rho, X[slot(X_FT2, ii)])
                X[slot(X_AWS, ii)] = fma(aw, aw, X[slot(X_AWS, ii)])
                X[slot(X_FTS, ii)] = fma(rho, rho, X[slot(X_FTS, ii)])
            if not lean:
                X[slot(X_ER, ii)] = fma(w, sum_pr + p4r, X[slot(X_ER, ii)])
                X[slot(X_EV, ii)] = fma(w, sum_pv + p4v, X[slot(X_EV, ii)])
                X[slot(X_EM, ii)] = fma(w, sum_pm + p4m, X[slot(X_EM, ii)])
            X[slot(X_U, ii)] = u2
    if j1 < n_sub:
        return
    # the signals at the end of the step (a_end = z_s'' there) and the last terms of the sums
    m = RB_ROWS * (n_sub - 1)
    for ii in range(nb):
        P = PU if uniform else plant_of(X, ii)
        D = DU if uniform else damper_of(X, ii, variant)
        zs = X[slot(X_ZS, ii)]
        a_end = signals_at(variant, P, D, zs, X[slot(X_ZU, ii)], X[slot(X_DZS, ii)], X[slot(X_DZU, ii)], X[slot(X_S0, ii)],
                            X[slot(X_S1, ii)], X[slot(X_U, ii)], RB[slot(m + 4, ii)], RB[slot(m + 5, ii)], X[slot(X_T, ii)],
                            X[slot(X_ER, ii)], X[slot(X_EV, ii)], X[slot(X_EM, ii)], X[slot(X_V, ii)], X, X_G * ROW + ii,
                            ROW)
        X[slot(X_Z2, ii)] = fma(zs, zs, X[slot(X_Z2, ii)])
        X[slot(X_A2, ii)] = fma(a_end, a_end, X[slot(X_A2, ii)])
        if wk:
            # samples so far: t = 0 and the end of each of the episode's sub-steps
            wk_signals(X[slot(X_AW, ii)], X[slot(X_AW2, ii)], X[slot(X_FT2, ii)], X[slot(X_K, ii)] + (n_sub + 1.0), X,
                        X_G * ROW + ii, ROW)


# one compiled integrator per damper specialisation: a function of its own, compiled for each
# constant variant (with ``lean``, ``uniform`` and ``wk``), so that its arrays are plain arguments
# (no reference counting in the loop), and with numpy's error model (a division raises no
# exception: the divergence test catches inf/nan); either would stop SIMD. Each compiled loop holds
# one model's and one form's arithmetic only.
@njit(cache=True, error_model="numpy")
def integrate_variant(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC):
    """The integrator of ``variant``, full or ``lean``, with per-env or ``uniform`` parameters,
    with or without the W_k filter (``wk``, coefficients ``WKC``): ``integrate`` with the four
    constants (a stepper's closure values)."""
    integrate(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC)


def integrator(variant: int, lean: bool, uniform: bool, wk: bool = False):
    """A compiled ``f(X, RB, nb, j0, j1, n_sub, h, C)``: the steppers' integrator of ``variant``,
    full or ``lean``, with per-env or ``uniform`` parameters, with or without the W_k filter (its
    coefficients from the config vector C), callable from Python (benchmarks, tests)."""
    variant, lean, uniform, wk = int(variant), bool(lean), bool(uniform), bool(wk)

    @njit(cache=True)
    def integrate_block(X, RB, nb, j0, j1, n_sub, h, C):
        integrate_variant(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, wk_coefficients(C))

    return integrate_block


@njit(cache=True)
def record_signals(X, RB, nb, j, k0, h, b0, rec, uniform, wk):
    """Signals after sub-step j of every env of the block into ``rec`` (record mode), those of
    the W_k filter where the config runs it (``wk``: the integrator's W_k form has fed it the sub-step)."""
    m = RB_ROWS * j
    for ii in range(nb):
        if X[slot(X_RS, ii)] != 0.0:
            continue
        P = plant_of(X, 0 if uniform else ii)
        D = damper_of(X, 0 if uniform else ii, GENERIC)
        signals_at(GENERIC, P, D, X[slot(X_ZS, ii)], X[slot(X_ZU, ii)], X[slot(X_DZS, ii)], X[slot(X_DZU, ii)],
                    X[slot(X_S0, ii)], X[slot(X_S1, ii)], X[slot(X_U, ii)], RB[slot(m + 4, ii)], RB[slot(m + 5, ii)],
                    (k0[ii] + j + 1) * h, X[slot(X_ER, ii)], X[slot(X_EV, ii)], X[slot(X_EM, ii)], X[slot(X_V, ii)],
                    rec[b0 + ii, j], 0, 1)
        if wk:
            wk_signals(X[slot(X_AW, ii)], X[slot(X_AW2, ii)], X[slot(X_FT2, ii)], k0[ii] + j + 2.0, rec[b0 + ii, j], 0, 1)


@njit(cache=True, inline="always")
def finite_state(X, ii):
    """Divergence test: a non-finite state, a state beyond DIVERGED, or an overflowing
    acceleration."""
    zs, zu, dzs, dzu = X[slot(X_ZS, ii)], X[slot(X_ZU, ii)], X[slot(X_DZS, ii)], X[slot(X_DZU, ii)]
    total = (zs + zu + dzs + dzu + X[slot(X_S0, ii)] + X[slot(X_S1, ii)] + X[slot(X_ER, ii)] + X[slot(X_EV, ii)]
             + X[slot(X_EM, ii)] + X[slot(X_A2, ii)])
    if not math.isfinite(total):
        return False
    return abs(zs) + abs(zu) < DIVERGED and abs(dzs) + abs(dzu) < DIVERGED
