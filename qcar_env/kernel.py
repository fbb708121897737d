"""The compiled physics kernel: the only place where the quarter car (paper eqs. (1)-(2)), the
damper models and the roads are evaluated.

Everything per env lives in one float64 row of a batch array ``W`` (N, WIDTH):

    [ state | plant | damper | road | episode | pending plant | damper | road | episode ]

``state`` holds z_s, z_u, ż_s, ż_u, two damper states, the applied voltage, the road-filter
state, three energy integrals and the sub-step counter; ``plant`` the vehicle parameters and
core options (wiring, lag, lift-off, end stops); ``damper`` and ``road`` the packed model rows;
``episode`` the sensor-noise key, the step count and the autoreset flag. The ``pending`` blocks
hold the next episode (drawn in Python at the previous reset) so that autoreset happens inside
the one compiled call per step. A single env is a batch of one.

Integration: fixed-step RK4 at h = sim_dt with the commanded voltage held over each control
step of n_sub sub-steps; the current driver u' = -η(u - v) and the road are evaluated in closed
form at every stage; Spencer's stiff evolutionary variable by its exact map (dampers/spencer.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import _rng
from .dampers.core import damper_rhs, stage_s1
from .roads import iso8608
from .roads.core import ROAD_WIDTH, filter_gains, filter_input, initial_filter_state, road_eval

# ---- state block
S_ZS, S_ZU, S_DZS, S_DZU, S_D0, S_D1, S_U, S_ZR, S_EROAD, S_EVISC, S_EMR, S_K = range(12)
N_STATE = 12
# ---- plant block (vehicle + core options)
P_MS, P_MU, P_KS, P_KU, P_CS, P_CU, P_G, P_LIFTOFF, P_STOP, P_KSTOP, P_WIRING, P_ETA = range(12)
N_PLANT = 12
WIRING_RELATIVE = 0
WIRING_SPRUNG = 1
N_DAMPER = 14
# ---- episode block
E_KEY, E_STEP, E_NEEDS_RESET, E_STATUS = range(4)
N_EPISODE = 4

O_STATE = 0
O_PLANT = O_STATE + N_STATE
O_DAMPER = O_PLANT + N_PLANT
O_ROAD = O_DAMPER + N_DAMPER
O_EPISODE = O_ROAD + ROAD_WIDTH
SPEC_WIDTH = N_PLANT + N_DAMPER + ROAD_WIDTH + N_EPISODE
O_SPEC = O_PLANT
O_PENDING = O_EPISODE + N_EPISODE
WIDTH = O_PENDING + SPEC_WIDTH

# ---- signals (one row per env, computed at the end of every control step)
SIGNALS: tuple[str, ...] = (
    "z_s", "dz_s", "z_u", "dz_u", "ddz_s", "ddz_u", "travel", "dtravel", "voltage", "road", "droad",
    "force", "tyre_force", "contact_force", "damper_state_0", "damper_state_1", "t", "e_road", "e_visc",
    "e_mr", "e_stored", "voltage_cmd",
)
SIG = {name: i for i, name in enumerate(SIGNALS)}
N_SIG = len(SIGNALS)
(G_ZS, G_DZS, G_ZU, G_DZU, G_DDZS, G_DDZU, G_TRAVEL, G_DTRAVEL, G_VOLT, G_ROAD, G_DROAD, G_FORCE, G_TYRE,
 G_CONTACT, G_D0, G_D1, G_T, G_EROAD, G_EVISC, G_EMR, G_ESTORED, G_VCMD) = range(N_SIG)

# ---- config vector (shared by the batch)
(C_NSUB, C_H, C_MAXSTEPS, C_VMAX, C_NORMACT, C_WZ, C_ZREF, C_WA, C_AREF, C_WTRAVEL, C_TRAVEL_LIM, C_WVOLT,
 C_AUTORESET, C_NOBS) = range(14)
C_OBS = 16
K_MAX = 32
C_WIDTH = C_OBS + 4 * K_MAX  # obs index, noise std, low, high
AUTORESET_NONE, AUTORESET_NEXT, AUTORESET_SAME = 0, 1, 2

# ---- outputs per env
OUT_REWARD, OUT_TERMINATED, OUT_TRUNCATED, OUT_RESET, OUT_STATUS = range(5)
N_OUT = 5
STATUS_OK, STATUS_NONFINITE = 0, 1
#: |z_s| + |z_u| [m] or |z_s'| + |z_u'| [m/s] beyond which the integration counts as diverged
DIVERGED = 1.0e4


@njit(cache=True, inline="always")
def plant_rhs(P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa):
    """Eq. (2) with U_c = fa - F_mr: the MR force enters the sprung mass with a minus sign and the
    unsprung mass with a plus (U_c = 0 and no damper gives eq. (1)).

    Returns (z_s'', z_u'', s0', s1', F_mr, tyre force, road power, viscous power, MR power).
    """
    x = zs - zu
    v = dzs - dzu
    if P[P_WIRING] == WIRING_SPRUNG:
        F, ds0, ds1 = damper_rhs(D, zs, dzs, u, s0, s1)
    else:
        F, ds0, ds1 = damper_rhs(D, x, v, u, s0, s1)
    fs = P[P_KS] * x + P[P_CS] * v + F - fa
    trav = P[P_STOP]
    if x > trav:
        fs += P[P_KSTOP] * (x - trav)
    elif x < -trav:
        fs += P[P_KSTOP] * (x + trav)
    vt = dr - dzu
    fk = P[P_KU] * (r - zu)
    ft = fk + P[P_CU] * vt
    if P[P_LIFTOFF] != 0.0:
        fmin = -(P[P_MS] + P[P_MU]) * P[P_G]
        if ft < fmin:
            ft = fmin
        if fk < fmin:
            fk = fmin
    # the tyre absorbs ft (r' - z_u'); the part that is not the rate of its stored energy
    # (_stored_energy) is dissipated: c_u (r' - z_u')^2 in contact
    pv = P[P_CS] * v * v + (ft - fk) * vt
    return -fs / P[P_MS], (fs + ft) / P[P_MU], ds0, ds1, F, ft, ft * dr, pv, F * v


@njit(cache=True, inline="always")
def _damper_x(P, zs, zu):
    if P[P_WIRING] == WIRING_SPRUNG:
        return zs
    return zs - zu


@njit(cache=True, inline="always")
def _stored_energy(P, zs, zu, dzs, dzu, r):
    """Kinetic + spring energy about static equilibrium. With tyre lift-off the tyre's potential
    continues linearly (slope = the static load) once its spring force would pull the wheel
    down: in flight the static load alone acts, as gravity does."""
    x = zs - zu
    e = 0.5 * (P[P_MS] * dzs * dzs + P[P_MU] * dzu * dzu + P[P_KS] * x * x)
    d = r - zu
    w = (P[P_MS] + P[P_MU]) * P[P_G]
    if P[P_LIFTOFF] != 0.0 and P[P_KU] * d < -w:
        e += 0.5 * w * w / P[P_KU] - w * (d + w / P[P_KU])
    else:
        e += 0.5 * P[P_KU] * d * d
    ex = abs(x) - P[P_STOP]
    if ex > 0.0:
        e += 0.5 * P[P_KSTOP] * ex * ex
    return e


@njit(cache=True)
def _signals(Wi, h, v_cmd, sig):
    """Fill ``sig`` with every signal at the row's current state."""
    P = Wi[O_PLANT:O_PLANT + N_PLANT]
    D = Wi[O_DAMPER:O_DAMPER + N_DAMPER]
    R = Wi[O_ROAD:O_ROAD + ROAD_WIDTH]
    k = Wi[S_K]
    t = k * h
    a, g = filter_gains(R)
    gw = filter_input(R, g, int(k), 1.0 / math.sqrt(h))
    r, dr = road_eval(R, t, Wi[S_ZR], a, gw, 1.0, t + 0.5 * h)
    zs, zu, dzs, dzu = Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU]
    u = Wi[S_U]
    a_s, a_u, _, _, F, ft, _, _, _ = plant_rhs(P, D, zs, zu, dzs, dzu, Wi[S_D0], Wi[S_D1], u, r, dr, 0.0)
    sig[G_ZS] = zs
    sig[G_DZS] = dzs
    sig[G_ZU] = zu
    sig[G_DZU] = dzu
    sig[G_DDZS] = a_s
    sig[G_DDZU] = a_u
    sig[G_TRAVEL] = zs - zu
    sig[G_DTRAVEL] = dzs - dzu
    sig[G_VOLT] = u
    sig[G_ROAD] = r
    sig[G_DROAD] = dr
    sig[G_FORCE] = F
    sig[G_TYRE] = ft
    sig[G_CONTACT] = (P[P_MS] + P[P_MU]) * P[P_G] + ft
    sig[G_D0] = Wi[S_D0]
    sig[G_D1] = Wi[S_D1]
    sig[G_T] = t
    sig[G_EROAD] = Wi[S_EROAD]
    sig[G_EVISC] = Wi[S_EVISC]
    sig[G_EMR] = Wi[S_EMR]
    sig[G_ESTORED] = _stored_energy(P, zs, zu, dzs, dzu, r)
    sig[G_VCMD] = v_cmd
    return a_s


@njit(cache=True)
def advance(Wi, n_sub, h, v_cmd, sig, rec):
    """Advance one env row by n_sub RK4 sub-steps holding the commanded voltage v_cmd.

    Writes the end-of-step signals into ``sig`` (and, when ``rec`` has n_sub rows, the signals
    after every sub-step into ``rec``). Returns (status, mean z_s^2, mean z_s''^2) over the
    sub-step ends. On a non-finite state the row is restored to its value before the call and
    status is STATUS_NONFINITE.
    """
    P = Wi[O_PLANT:O_PLANT + N_PLANT]
    D = Wi[O_DAMPER:O_DAMPER + N_DAMPER]
    R = Wi[O_ROAD:O_ROAD + ROAD_WIDTH]
    zs, zu, dzs, dzu = Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU]
    s0, s1, u = Wi[S_D0], Wi[S_D1], Wi[S_U]
    zr, er, ev, em = Wi[S_ZR], Wi[S_EROAD], Wi[S_EVISC], Wi[S_EMR]
    k = int(Wi[S_K])
    eta = P[P_ETA]
    if eta > 0.0:
        eh = math.exp(-0.5 * eta * h)
    else:
        eh = 0.0
        u = v_cmd  # no current driver: the command applies from the start of the step
    a, g = filter_gains(R)
    e_half = math.exp(-a * 0.5 * h)
    e_full = e_half * e_half
    inv_sqrt_h = 1.0 / math.sqrt(h)
    hh = 0.5 * h
    sum_z2 = 0.0
    sum_a2 = 0.0
    record = rec.shape[0] == n_sub
    if record:
        saved = Wi[:N_STATE].copy()
    else:
        saved = Wi[:N_STATE]
    for j in range(n_sub):
        t = k * h
        gw = filter_input(R, g, k, inv_sqrt_h)
        tm = t + hh
        r0, dr0 = road_eval(R, t, zr, a, gw, 1.0, tm)
        r1, dr1 = road_eval(R, tm, zr, a, gw, e_half, tm)
        r2, dr2 = road_eval(R, t + h, zr, a, gw, e_full, tm)
        u1 = v_cmd + (u - v_cmd) * eh
        u2 = v_cmd + (u1 - v_cmd) * eh
        x0 = _damper_x(P, zs, zu)
        # the four RK4 stages, written out (a shared inline stage function measured 20 % slower)
        # stage 1
        a1s, a1u, q10, q11, _, _, p1r, p1v, p1m = plant_rhs(P, D, zs, zu, dzs, dzu, s0, s1, u, r0, dr0, 0.0)
        if j > 0:
            sum_z2 += zs * zs
            sum_a2 += a1s * a1s
        # stage 2
        zs2 = zs + hh * dzs
        zu2 = zu + hh * dzu
        vs2 = dzs + hh * a1s
        vu2 = dzu + hh * a1u
        s02 = s0 + hh * q10
        s12 = stage_s1(D, s1 + hh * q11, _damper_x(P, zs2, zu2) - x0, hh * q10)
        a2s, a2u, q20, q21, _, _, p2r, p2v, p2m = plant_rhs(P, D, zs2, zu2, vs2, vu2, s02, s12, u1, r1, dr1, 0.0)
        # stage 3
        zs3 = zs + hh * vs2
        zu3 = zu + hh * vu2
        vs3 = dzs + hh * a2s
        vu3 = dzu + hh * a2u
        s03 = s0 + hh * q20
        s13 = stage_s1(D, s1 + hh * q21, _damper_x(P, zs3, zu3) - x0, hh * q20)
        a3s, a3u, q30, q31, _, _, p3r, p3v, p3m = plant_rhs(P, D, zs3, zu3, vs3, vu3, s03, s13, u1, r1, dr1, 0.0)
        # stage 4
        zs4 = zs + h * vs3
        zu4 = zu + h * vu3
        vs4 = dzs + h * a3s
        vu4 = dzu + h * a3u
        s04 = s0 + h * q30
        s14 = stage_s1(D, s1 + h * q31, _damper_x(P, zs4, zu4) - x0, h * q30)
        a4s, a4u, q40, q41, _, _, p4r, p4v, p4m = plant_rhs(P, D, zs4, zu4, vs4, vu4, s04, s14, u2, r2, dr2, 0.0)
        w = h / 6.0
        zs = zs + w * (dzs + 2.0 * vs2 + 2.0 * vs3 + vs4)
        zu = zu + w * (dzu + 2.0 * vu2 + 2.0 * vu3 + vu4)
        dzs = dzs + w * (a1s + 2.0 * a2s + 2.0 * a3s + a4s)
        dzu = dzu + w * (a1u + 2.0 * a2u + 2.0 * a3u + a4u)
        ds0 = w * (q10 + 2.0 * q20 + 2.0 * q30 + q40)
        s1 = stage_s1(D, s1 + w * (q11 + 2.0 * q21 + 2.0 * q31 + q41), _damper_x(P, zs, zu) - x0, ds0)
        s0 = s0 + ds0
        er += w * (p1r + 2.0 * p2r + 2.0 * p3r + p4r)
        ev += w * (p1v + 2.0 * p2v + 2.0 * p3v + p4v)
        em += w * (p1m + 2.0 * p2m + 2.0 * p3m + p4m)
        u = u2
        zr, _ = iso8608.filtered(zr, a, gw, e_full)
        k += 1
        if record:
            Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU] = zs, zu, dzs, dzu
            Wi[S_D0], Wi[S_D1], Wi[S_U], Wi[S_ZR] = s0, s1, u, zr
            Wi[S_EROAD], Wi[S_EVISC], Wi[S_EMR], Wi[S_K] = er, ev, em, k
            _signals(Wi, h, v_cmd, rec[j])
    # divergence: a non-finite state, a state beyond DIVERGED, or an overflowing acceleration
    a_end = plant_rhs(P, D, zs, zu, dzs, dzu, s0, s1, u, r2, dr2, 0.0)[0]
    finite = math.isfinite(zs + zu + dzs + dzu + s0 + s1 + er + ev + em + sum_a2 + a_end * a_end)
    if finite:
        finite = abs(zs) + abs(zu) < DIVERGED and abs(dzs) + abs(dzu) < DIVERGED
    if not finite:
        if record:
            Wi[:N_STATE] = saved
        return STATUS_NONFINITE, 0.0, 0.0
    Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU] = zs, zu, dzs, dzu
    Wi[S_D0], Wi[S_D1], Wi[S_U], Wi[S_ZR] = s0, s1, u, zr
    Wi[S_EROAD], Wi[S_EVISC], Wi[S_EMR], Wi[S_K] = er, ev, em, k
    _signals(Wi, h, v_cmd, sig)
    sum_z2 += zs * zs
    sum_a2 += a_end * a_end
    return STATUS_OK, sum_z2 / n_sub, sum_a2 / n_sub


@njit(cache=True)
def init_row(Wi, h, sig):
    """Start an episode from the row's current spec: the car at rest in static equilibrium on
    the road height r(0); damper states, voltage and energies zero; road filter stationary."""
    R = Wi[O_ROAD:O_ROAD + ROAD_WIDTH]
    for s in range(N_STATE):
        Wi[s] = 0.0
    zr = initial_filter_state(R)
    a, g = filter_gains(R)
    r0, _ = road_eval(R, 0.0, zr, a, filter_input(R, g, 0, 1.0 / math.sqrt(h)), 1.0, 0.5 * h)
    Wi[S_ZR] = zr
    Wi[S_ZS] = r0
    Wi[S_ZU] = r0
    Wi[O_EPISODE + E_STEP] = 0.0
    Wi[O_EPISODE + E_NEEDS_RESET] = 0.0
    Wi[O_EPISODE + E_STATUS] = 0.0
    _signals(Wi, h, 0.0, sig)


@njit(cache=True, inline="always")
def write_obs(Wi, C, sig, obs_i):
    """Observation = selected signals + optional Gaussian sensor noise, clipped to the bounds."""
    n = int(C[C_NOBS])
    key = Wi[O_EPISODE + E_KEY]
    base = int(Wi[O_EPISODE + E_STEP]) * K_MAX
    for j in range(n):
        x = sig[int(C[C_OBS + j])]
        std = C[C_OBS + K_MAX + j]
        if std > 0.0:
            x += std * _rng.normal(key, base + j)
        lo = C[C_OBS + 2 * K_MAX + j]
        hi = C[C_OBS + 3 * K_MAX + j]
        if x < lo:
            x = lo
        elif x > hi:
            x = hi
        obs_i[j] = x


@njit(cache=True, inline="always")
def _load_pending(Wi):
    for j in range(SPEC_WIDTH):
        Wi[O_SPEC + j] = Wi[O_PENDING + j]


@njit(cache=True, inline="always")
def _step_one(W, i, C, action, obs, sig, out, final_obs, final_sig, rec):
    Wi = W[i]
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    mode = int(C[C_AUTORESET])
    out[i, OUT_RESET] = 0.0
    if mode == AUTORESET_NEXT and Wi[O_EPISODE + E_NEEDS_RESET] != 0.0:
        _load_pending(Wi)
        init_row(Wi, h, sig[i])
        write_obs(Wi, C, sig[i], obs[i])
        out[i, OUT_REWARD] = 0.0
        out[i, OUT_TERMINATED] = 0.0
        out[i, OUT_TRUNCATED] = 0.0
        out[i, OUT_RESET] = 1.0
        out[i, OUT_STATUS] = 0.0
        return
    vmax = C[C_VMAX]
    v = action
    if C[C_NORMACT] != 0.0:
        v = 0.5 * (v + 1.0) * vmax
    if v < 0.0:
        v = 0.0
    elif v > vmax:
        v = vmax
    status, mz, ma = advance(Wi, n_sub, h, v, sig[i], rec[i])
    if status != STATUS_OK:
        _signals(Wi, h, v, sig[i])  # the last finite state
        mz = Wi[S_ZS] * Wi[S_ZS]
        ma = sig[i, G_DDZS] * sig[i, G_DDZS]
    z_ref = C[C_ZREF]
    a_ref = C[C_AREF]
    reward = -(C[C_WZ] * mz / (z_ref * z_ref) + C[C_WA] * ma / (a_ref * a_ref))
    lim = C[C_TRAVEL_LIM]
    ex = abs(sig[i, G_TRAVEL]) - lim
    if ex > 0.0:
        reward -= C[C_WTRAVEL] * (ex / lim) ** 2
    vr = v / vmax
    reward -= C[C_WVOLT] * vr * vr
    step = Wi[O_EPISODE + E_STEP] + 1.0
    Wi[O_EPISODE + E_STEP] = step
    Wi[O_EPISODE + E_STATUS] = status
    terminated = status != STATUS_OK
    max_steps = C[C_MAXSTEPS]
    truncated = (not terminated) and max_steps > 0 and step >= max_steps
    write_obs(Wi, C, sig[i], obs[i])
    out[i, OUT_REWARD] = reward
    out[i, OUT_TERMINATED] = 1.0 if terminated else 0.0
    out[i, OUT_TRUNCATED] = 1.0 if truncated else 0.0
    out[i, OUT_STATUS] = status
    if terminated or truncated:
        if mode == AUTORESET_NEXT:
            Wi[O_EPISODE + E_NEEDS_RESET] = 1.0
        elif mode == AUTORESET_SAME:
            for j in range(obs.shape[1]):
                final_obs[i, j] = obs[i, j]
            for j in range(N_SIG):
                final_sig[i, j] = sig[i, j]
            _load_pending(Wi)
            init_row(Wi, h, sig[i])
            write_obs(Wi, C, sig[i], obs[i])
            out[i, OUT_RESET] = 1.0


@njit(cache=True)
def step_batch(W, C, actions, obs, sig, out, final_obs, final_sig, rec):
    """One control step for every env of the batch (sub-steps, action mapping and clipping,
    reward, time limit, autoreset, observation write)."""
    for i in range(W.shape[0]):
        _step_one(W, i, C, actions[i], obs, sig, out, final_obs, final_sig, rec)


@njit(cache=True, parallel=True)
def step_batch_parallel(W, C, actions, obs, sig, out, final_obs, final_sig, rec):
    """``step_batch`` with the envs spread over numba's threads (a separate function, so that
    numba's cache keeps the two compilations apart)."""
    for i in prange(W.shape[0]):
        _step_one(W, i, C, actions[i], obs, sig, out, final_obs, final_sig, rec)


@njit(cache=True)
def reset_rows(W, C, idx, obs, sig):
    """Start new episodes in rows ``idx`` from their current spec and write their observations."""
    h = C[C_H]
    for m in range(idx.shape[0]):
        i = idx[m]
        init_row(W[i], h, sig[i])
        write_obs(W[i], C, sig[i], obs[i])


@njit(cache=True)
def road_profile(R, h, n):
    """(r, r') at the first n sub-step boundaries of a road row, as the kernel sees it."""
    r = np.empty(n)
    dr = np.empty(n)
    zr = initial_filter_state(R)
    a, g = filter_gains(R)
    e_half = math.exp(-a * 0.5 * h)
    e_full = e_half * e_half  # exactly as advance() forms it
    inv_sqrt_h = 1.0 / math.sqrt(h)
    for k in range(n):
        gw = filter_input(R, g, k, inv_sqrt_h)
        r[k], dr[k] = road_eval(R, k * h, zr, a, gw, 1.0, (k + 0.5) * h)
        zr, _ = iso8608.filtered(zr, a, gw, e_full)
    return r, dr


@njit(cache=True)
def rhs_at(P, D, x, u, r, dr, fa):
    """Plant right-hand side at a state vector x = [z_s, z_u, ż_s, ż_u, s0, s1] (for
    linearisation and independent ODE solvers): returns dx/dt and the MR force."""
    out = np.empty(6)
    a_s, a_u, d0, d1, F, _, _, _, _ = plant_rhs(P, D, x[0], x[1], x[2], x[3], x[4], x[5], u, r, dr, fa)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = a_s
    out[3] = a_u
    out[4] = d0
    out[5] = d1
    return out, F
