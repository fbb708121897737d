"""A control step's two block phases around the integration: ``begin_block`` copies a block of
envs into its scratch and fills its road buffer, ``end_block`` writes the results back (state,
signals, reward, time limit, flags, observations, autoresets), in whole-row passes that compile
to SIMD loops (docs/architecture.md, "How a step runs")."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, uintp

from .episode import obs_block, restart_next_step, restart_same_step, reward, reward_of, reward_terms
from .integrator import finite_state
from .layout import *  # noqa: F403  (the row constants)
from .plant import load_ratio, signals
from .pointers import flat
from .road import road_buffer

#: the batch arrays of a step that ``end_block`` writes (``stepper``'s arguments). The phases take
#: the arrays they use: each array argument of a compiled call costs its passing (docs/performance.md)
BatchArrays = namedtuple("BatchArrays", "W C actions obs sig out final_obs final_sig")
#: one block's scratch (``scratch``): the state and working rows X (N_X rows ROW apart), the road
#: buffer RB, the gathered road rows RR of the envs in FILL, the sub-step counters K0; the road
#: filter's keys KEY and counters KF (one per env with a filter), the filter draws NZ, each env's
#: column of them NC; the envs with a component to fill FILL, the env of each entry of a block pass
#: PASS and the sampled noise's SplitMix64 states SM (``road.road_buffer``); the observation rows OB
Scratch = namedtuple("Scratch", "X RB RR K0 KF NC FILL PASS NZ KEY SM OB")


@njit(cache=True, inline="always")
def copy_rows(dst, d0, d_row, d_env, src, s0, s_row, rows, nb):
    """dst[d0 + r d_row + ii d_env] = src[s0 + r s_row + ii] for rows r and envs ii < nb: one
    SIMD loop over the envs per row, or for a few envs (the single env) one loop over the rows
    per env, which spares a loop set-up per row."""
    if nb < 4:
        for ii in range(nb):
            for r in range(rows):
                dst[uintp(d0 + r * d_row + ii * d_env)] = src[uintp(s0 + r * s_row + ii)]
        return
    for r in range(rows):
        for ii in range(nb):
            dst[uintp(d0 + r * d_row + ii * d_env)] = src[uintp(s0 + r * s_row + ii)]


@njit(cache=True, inline="always")
def scratch(n_sub):
    """One block's scratch (``Scratch``) for n_sub sub-steps per control step."""
    return Scratch(np.empty(N_X * ROW), np.empty(RB_ROWS * n_sub * ROW), np.empty(ROAD_WIDTH * BLOCK),
                   np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64),
                   np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64), np.empty(n_sub * NZ_STRIDE),
                   np.empty(BLOCK), np.empty(BLOCK, dtype=np.uint64), np.empty(K_MAX * ROW))


@njit(cache=True, error_model="numpy")
def begin_block(W, C, actions, b0, nb, s):
    """Start a control step for envs b0 .. b0 + nb - 1 (nb <= BLOCK) of the batch (its W, config
    vector C and actions) in the block scratch ``s`` (``Scratch``): their state and parameters into
    X (whole rows: W holds one row per variable), the mapped and clipped actions, the NEXT_STEP
    restart flags (row X_RS: those envs are integrated with the others and their results
    dropped, ``end_block``), the sub-step counters K0 and the road buffer RB
    (``road.road_buffer``)."""
    X, K0 = s.X, s.K0
    n = W.shape[1]
    Wf = flat(W)
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    vmax = C[C_VMAX]
    norm = C[C_NORMACT] != 0.0
    next_step = int(C[C_AUTORESET]) == AUTORESET_NEXT
    # (the W_k filter's rows only where the config runs it)
    copy_rows(X, 0, ROW, 1, Wf, b0, n, S_WK, nb)
    if C[C_WK] != 0.0:
        copy_rows(X, S_WK * ROW, ROW, 1, Wf, S_WK * n + b0, n, N_STATE - S_WK, nb)
    if C[C_UNIFORM] != 0.0:  # the same parameters in every env: the first env's only
        for r in range(N_STATE, N_COPY):
            X[uintp(r * ROW)] = Wf[uintp(r * n + b0)]
    else:
        copy_rows(X, N_STATE * ROW, ROW, 1, Wf, N_STATE * n + b0, n, N_COPY - N_STATE, nb)
    # (one loop per written array: each vectorises without run-time alias checks)
    o_eta = (O_PLANT + P_ETA) * n + b0
    for ii in range(nb):
        v = actions[uintp(b0 + ii)]
        if norm:
            v = 0.5 * (v + 1.0) * vmax
        if v < 0.0:
            v = 0.0
        elif v > vmax:
            v = vmax
        X[slot(X_V, ii)] = v
        X[slot(X_Z2, ii)] = 0.0
        X[slot(X_A2, ii)] = 0.0
        X[slot(X_AWS, ii)] = 0.0
        X[slot(X_FTS, ii)] = 0.0
        X[slot(X_T, ii)] = (X[slot(X_K, ii)] + n_sub) * h
        if not Wf[uintp(o_eta + ii)] > 0.0:
            X[slot(X_U, ii)] = v  # no current driver: the command applies from the start of the step
    o_reset = (O_EPISODE + E_NEEDS_RESET) * n + b0
    flag = 1.0 if next_step else 0.0
    for ii in range(nb):
        X[slot(X_RS, ii)] = flag if Wf[uintp(o_reset + ii)] != 0.0 else 0.0
    for ii in range(nb):
        K0[ii] = int(X[slot(X_K, ii)])
    road_buffer(Wf, n, b0, nb, n_sub, h, s)


@njit(cache=True, error_model="numpy")
def end_block(a, b0, nb, X, OB):
    """Finish the control step of envs b0 .. b0 + nb - 1 of the batch ``a`` (``BatchArrays``) from
    the block scratch's rows X and observation rows OB (``Scratch``), in whole-row passes: the divergence
    test, the state of the finite envs back into W (a diverged env keeps its last finite state),
    the signals, reward, time limit and flags, the observations (``obs_block``); then per env
    the rare cases: a diverged env's signals at its last finite state, and the restarts."""
    W, C, obs, sig, out, final_obs, final_sig = a.W, a.C, a.obs, a.sig, a.out, a.final_obs, a.final_sig
    n = W.shape[1]
    Wf = flat(W)
    Sf = flat(sig)
    Of = flat(out)
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    mode = int(C[C_AUTORESET])
    n_bad = 0
    for ii in range(nb):
        ok = finite_state(X, ii) or X[slot(X_RS, ii)] != 0.0
        X[slot(X_OK, ii)] = 1.0 if ok else 0.0
        n_bad += 0 if ok else 1
    # the dynamic state rows (the episode's constants S_FA .. S_WK do not change; the W_k filter's
    # rows follow them, where the config runs it)
    n_rows = N_STATE if C[C_WK] != 0.0 else S_FA
    for r in range(n_rows):
        if r >= S_FA and r < S_WK:
            continue
        base = r * n + b0
        add = float(n_sub) if r == S_K else 0.0
        # (a select, not a conditional store, which LLVM makes a masked store, slow on AMD; in
        # this form, the new value loaded under the condition, it keeps a plain store: with both
        # values loaded first it folded the select back into a masked store)
        for ii in range(nb):
            old = Wf[uintp(base + ii)]
            Wf[uintp(base + ii)] = X[slot(r, ii)] + add if X[slot(X_OK, ii)] != 0.0 else old
    copy_rows(Sf, b0, n, 1, X, X_G * ROW, ROW, N_SIG, nb)
    # (separate loops per written array, so that each vectorises without run-time alias checks)
    terms = reward_terms(C)
    for ii in range(nb):
        Of[batch_slot(OUT_REWARD, n, b0 + ii)] = reward_of(terms, X[slot(X_Z2, ii)] / n_sub, X[slot(X_A2, ii)] / n_sub,
                                                     X[slot(X_G + G_TRAVEL, ii)], X[slot(X_V, ii)],
                                                     X[slot(X_AWS, ii)] / n_sub, X[slot(X_FTS, ii)] / n_sub)
    for ii in range(nb):
        X[slot(X_STEP, ii)] = Wf[batch_slot(O_EPISODE + E_STEP, n, b0 + ii)] + 1.0
        X[slot(X_KEY, ii)] = Wf[batch_slot(O_EPISODE + E_KEY, n, b0 + ii)]
    max_steps = C[C_MAXSTEPS]
    for ii in range(nb):
        ok = X[slot(X_OK, ii)] != 0.0
        truncated = ok and max_steps > 0 and X[slot(X_STEP, ii)] >= max_steps
        Of[batch_slot(OUT_TERMINATED, n, b0 + ii)] = 0.0 if ok else 1.0
        Of[batch_slot(OUT_TRUNCATED, n, b0 + ii)] = 1.0 if truncated else 0.0
        Of[batch_slot(OUT_RESET, n, b0 + ii)] = 0.0
        Of[batch_slot(OUT_STATUS, n, b0 + ii)] = STATUS_OK if ok else STATUS_NONFINITE
    next_step = mode == AUTORESET_NEXT
    n_done = 0
    for ii in range(nb):
        i = b0 + ii
        Wf[batch_slot(O_EPISODE + E_STEP, n, i)] = X[slot(X_STEP, ii)]
        Wf[batch_slot(O_EPISODE + E_STATUS, n, i)] = Of[batch_slot(OUT_STATUS, n, i)]
        done = Of[batch_slot(OUT_TERMINATED, n, i)] != 0.0 or Of[batch_slot(OUT_TRUNCATED, n, i)] != 0.0
        n_done += 1 if done else 0
        needs = Wf[batch_slot(O_EPISODE + E_NEEDS_RESET, n, i)]  # (a select, as the state's writeback)
        Wf[batch_slot(O_EPISODE + E_NEEDS_RESET, n, i)] = 1.0 if done and next_step else needs
    if n_bad > 0:
        for ii in range(nb):
            if X[slot(X_OK, ii)] == 0.0:
                i = b0 + ii
                v = X[slot(X_V, ii)]
                signals(W[:, i], h, v, sig[:, i])  # the last finite state
                for g in range(N_SIG):
                    X[slot(X_G + g, ii)] = sig[g, i]
                zs = W[S_ZS, i]
                a = sig[G_DDZS, i]
                aw = sig[G_AW, i]
                q = load_ratio(W[O_PLANT:O_PLANT + N_PLANT, i], sig[G_TYRE, i])
                out[OUT_REWARD, i] = reward(C, zs * zs, a * a, sig[G_TRAVEL, i], v, aw * aw, q * q)
    obs_block(X, C, nb, OB)
    n_obs = int(C[C_NOBS])
    for ii in range(nb):
        for j in range(n_obs):
            obs[b0 + ii, j] = OB[slot(j, ii)]
    if mode == AUTORESET_NEXT:
        for ii in range(nb):
            if X[slot(X_RS, ii)] != 0.0:
                restart_next_step(W, b0 + ii, C, obs, sig, out)
    elif mode == AUTORESET_SAME and n_done > 0:
        for ii in range(nb):
            i = b0 + ii
            if out[OUT_TERMINATED, i] != 0.0 or out[OUT_TRUNCATED, i] != 0.0:
                restart_same_step(W, i, C, obs, sig, out, final_obs, final_sig)


@njit(cache=True)
def flag_block(sig, out, flags, b0, nb):
    """The bool flags (``FLAG_*``) of envs b0 .. b0 + nb - 1 from their outputs and signals,
    just written (``end_block``), and True in the rows after them; returns their counts of
    (auto)resets and terminations. (Not inlined: ``flat``'s error exit would give the parallel
    step's loop body a second exit, and numba runs such a loop serially.)"""
    n = out.shape[1]
    Of = flat(out)
    Sf = flat(sig)
    Ff = flags.reshape(flags.size)
    n_reset = 0
    n_terminated = 0
    for ii in range(nb):
        i = b0 + ii
        terminated = Of[batch_slot(OUT_TERMINATED, n, i)] != 0.0
        Ff[batch_slot(FLAG_TERMINATED, n, i)] = terminated
        Ff[batch_slot(FLAG_TRUNCATED, n, i)] = Of[batch_slot(OUT_TRUNCATED, n, i)] != 0.0
        Ff[batch_slot(FLAG_LIFT_OFF, n, i)] = Sf[batch_slot(G_CONTACT, n, i)] <= 0.0
        n_terminated += 1 if terminated else 0
        n_reset += 1 if Of[batch_slot(OUT_RESET, n, i)] != 0.0 else 0
    for r in range(N_FLAG, flags.shape[0]):
        for ii in range(nb):
            Ff[batch_slot(r, n, b0 + ii)] = True
    return n_reset, n_terminated


@njit(cache=True, inline="always")
def mark_uniform(C, uniform):
    """Record in the config vector whether the step's integrator reads the parameters once
    (``uniform``), so that ``begin_block`` copies them for the first env only: set by the
    compiled step itself, so the two always agree."""
    C[C_UNIFORM] = 1.0 if uniform else 0.0
