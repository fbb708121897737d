"""An episode's start, its observations and its reward: the parts of a step that are not the
integration (``integrator``) and that the single env, the vector env and the blocks share."""

from __future__ import annotations

import math

from numba import njit

from .. import _rng
from ..roads import iso8608
from ..roads.core import fill_window, filter_gains, filter_index, filter_input, initial_filter_state, road_eval
from .layout import *  # noqa: F403  (the row constants)
from .plant import load_ratio, signals
from .wk import wk_coefficients, wk_push, wk_signals


@njit(cache=True)
def init_row(Wi, C, sig):
    """Start an episode from the row's current spec: the car at rest in static equilibrium on
    the road height r(0); damper states, voltage and energies zero; road filter stationary; the
    W_k filter (where the config runs it) fed the first sample, at t = 0."""
    h = C[C_H]
    R = Wi[O_ROAD:O_ROAD + ROAD_WIDTH]
    for s in range(N_STATE):
        Wi[s] = 0.0
    zr = initial_filter_state(R)
    a, g = filter_gains(R)
    r0, _ = road_eval(R, 0.0, zr, a, filter_input(R, g, 0, 1.0 / math.sqrt(h)), 1.0, 0.5 * h)
    e_half = math.exp(-a * 0.5 * h)
    Wi[S_FA], Wi[S_FG], Wi[S_FE1], Wi[S_FE2] = a, g, e_half, e_half * e_half
    fi = filter_index(R)
    Wi[O_DIGEST + D_FKEY] = iso8608.filter_key(R, fi) if fi >= 0 else -1.0
    Wi[O_DIGEST + D_TLO], Wi[O_DIGEST + D_THI] = fill_window(R)
    eta = Wi[O_PLANT + P_ETA]
    Wi[S_EH] = math.exp(-0.5 * eta * h) if eta > 0.0 else 0.0
    Wi[S_ZR] = zr
    Wi[S_ZS] = r0
    Wi[S_ZU] = r0
    Wi[O_EPISODE + E_STEP] = 0.0
    Wi[O_EPISODE + E_NEEDS_RESET] = 0.0
    Wi[O_EPISODE + E_STATUS] = 0.0
    signals(Wi, h, 0.0, sig)
    if C[C_WK] != 0.0:
        P = Wi[O_PLANT:O_PLANT + N_PLANT]
        aw = wk_push(wk_coefficients(C), Wi, S_WK, 1, sig[G_DDZS])
        q = load_ratio(P, sig[G_TYRE])
        Wi[S_AW], Wi[S_AW2], Wi[S_FT2] = aw, aw * aw, q * q
        wk_signals(aw, aw * aw, q * q, 1.0, sig, 0, 1)


@njit(cache=True, inline="always")
def _obs_value(C, j, x, key, step):
    """Observation j from its signal value x: plus Gaussian sensor noise (counter step K_MAX + j
    of the episode's key), clipped to the bounds."""
    std = C[C_OBS + K_MAX + j]
    if std > 0.0:
        x += std * _rng.normal(key, step * K_MAX + j)
    return _clip(x, C[C_OBS + 2 * K_MAX + j], C[C_OBS + 3 * K_MAX + j])


@njit(cache=True, inline="always")
def _clip(x, lo, hi):
    if x < lo:
        return lo
    elif x > hi:
        return hi
    return x


@njit(cache=True, inline="always")
def write_obs(Wi, C, sig, obs_i):
    """Observation = selected signals + optional Gaussian sensor noise, clipped to the bounds."""
    key = Wi[O_EPISODE + E_KEY]
    step = int(Wi[O_EPISODE + E_STEP])
    for j in range(int(C[C_NOBS])):
        obs_i[j] = _obs_value(C, j, sig[int(C[C_OBS + j])], key, step)


@njit(cache=True, error_model="numpy")
def obs_block(X, C, nb, OB):
    """The observations of the nb envs of a block from their signals (rows X_G) into OB (rows of
    BLOCK values), one SIMD loop over the envs per observed signal."""
    for j in range(int(C[C_NOBS])):
        g = X_G + int(C[C_OBS + j])
        if C[C_OBS + K_MAX + j] > 0.0:
            for ii in range(nb):
                OB[slot(j, ii)] = _obs_value(C, j, X[slot(g, ii)], X[slot(X_KEY, ii)], int(X[slot(X_STEP, ii)]))
        else:  # no sensor noise on this signal: the same values without the draw in the loop
            lo = C[C_OBS + 2 * K_MAX + j]
            hi = C[C_OBS + 3 * K_MAX + j]
            for ii in range(nb):
                OB[slot(j, ii)] = _clip(X[slot(g, ii)], lo, hi)


@njit(cache=True, inline="always")
def _load_pending(Wi):
    for j in range(SPEC_WIDTH):
        Wi[O_SPEC + j] = Wi[O_PENDING + j]


@njit(cache=True, inline="always")
def restart_next_step(W, i, C, obs, sig, out):
    """NEXT_STEP autoreset: the pending episode starts; this step has no dynamics."""
    Wi = W[:, i]
    _load_pending(Wi)
    init_row(Wi, C, sig[:, i])
    write_obs(Wi, C, sig[:, i], obs[i])
    out[OUT_REWARD, i] = 0.0
    out[OUT_TERMINATED, i] = 0.0
    out[OUT_TRUNCATED, i] = 0.0
    out[OUT_RESET, i] = 1.0
    out[OUT_STATUS, i] = 0.0


@njit(cache=True, inline="always")
def reward_terms(C):
    """The reward's constants from the config vector, read once per block (``reward_of``)."""
    return (C[C_WZ], C[C_ZREF], C[C_WA], C[C_AREF], C[C_WTRAVEL], C[C_TRAVEL_LIM], C[C_WVOLT], C[C_VMAX], C[C_WAW],
            C[C_WTYRE], C[C_TYRE_REF])


@njit(cache=True, inline="always")
def reward_of(terms, mz, ma, travel, v, maw, mft):
    """The step's reward from the mean z_s^2 and z_s''^2 over its sub-steps, the suspension
    travel and the commanded voltage at its end, and the means of a_w^2 and of the squared tyre
    load ratio over its sub-steps (the W_k pass's; the Rewards table of ``QuarterCarMREnv``), with
    the constants ``terms`` (``reward_terms``): values, not reads of the config vector, so that
    a loop over envs holds no loads that the stores of its results might alias, and vectorises."""
    w_z, z_ref, w_a, a_ref, w_travel, lim, w_voltage, v_max, w_aw, w_tyre, tyre_ref = terms
    reward = -(w_z * mz / (z_ref * z_ref) + w_a * ma / (a_ref * a_ref))
    if w_aw != 0.0:
        reward -= w_aw * maw / (a_ref * a_ref)
    if w_tyre != 0.0:
        reward -= w_tyre * mft / (tyre_ref * tyre_ref)
    # a penalty of weight 0 is left out: subtracting its +0.0 would give the same value, and the
    # divisions are the costly part of the reward's SIMD loop (the travel and voltage weights are
    # 0 by default)
    if w_travel != 0.0:
        ex = abs(travel) - lim
        if ex > 0.0:
            reward -= w_travel * (ex / lim) * (ex / lim)
    if w_voltage != 0.0:
        vr = v / v_max
        reward -= w_voltage * vr * vr
    return reward


@njit(cache=True, inline="always")
def reward(C, mz, ma, travel, v, maw, mft):
    """``reward_of`` with the constants of the config vector C."""
    return reward_of(reward_terms(C), mz, ma, travel, v, maw, mft)


@njit(cache=True)
def restart_same_step(W, i, C, obs, sig, out, final_obs, final_sig):
    """SAME_STEP autoreset of a finished env: its final observation and signals, then the pending
    episode's start in the same step."""
    for j in range(obs.shape[1]):
        final_obs[i, j] = obs[i, j]
    for j in range(N_SIG):
        final_sig[j, i] = sig[j, i]
    Wi = W[:, i]
    _load_pending(Wi)
    init_row(Wi, C, sig[:, i])
    write_obs(Wi, C, sig[:, i], obs[i])
    out[OUT_RESET, i] = 1.0


@njit(cache=True)
def reset_rows(W, C, idx, obs, sig):
    """Start new episodes in rows ``idx`` from their current spec and write their observations."""
    for m in range(idx.shape[0]):
        i = idx[m]
        init_row(W[:, i], C, sig[:, i])
        write_obs(W[:, i], C, sig[:, i], obs[i])
