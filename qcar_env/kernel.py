"""The compiled physics kernel: the only place where the quarter car (paper eqs. (1)-(2)), the
damper models and the roads are evaluated.

Everything per env lives in one float64 column of a batch array ``W`` (WIDTH, N), one row per
variable (structure of arrays, so that a block of envs is copied and stepped with SIMD code):

    [ state | plant | damper | road | episode | road digest | pending plant | damper | road | episode ]

The signals ``sig`` (N_SIG, N), the outputs ``out`` (N_OUT, N) and the bool flags ``flags``
(N_FLAG + m, N) are laid out the same way; the observations ``obs`` (N, n_obs) as users see them.

``state`` holds z_s, z_u, ż_s, ż_u, two damper states, the applied voltage, the road-filter
state, three energy integrals and the sub-step counter; ``plant`` the vehicle parameters and
core options (wiring, lag, lift-off, end stops); ``damper`` and ``road`` the packed model rows;
``episode`` the sensor-noise key, the step count and the autoreset flag; ``road digest`` what
the step's road pass needs to know of the road without reading its rows. The ``pending`` blocks
hold the next episode (drawn in Python at the previous reset) so that autoreset happens inside
the one compiled call per step. A single env is a batch of one.

Integration: fixed-step RK4 at h = sim_dt with the commanded voltage held over each control
step of n_sub sub-steps; the current driver u' = -η(u - v) and the road are evaluated in closed
form at every stage; Spencer's stiff evolutionary variable by its exact map (dampers/spencer.py).

A step runs over blocks of BLOCK envs (docs/architecture.md, "How a step runs"): the block's
columns copied into a scratch of rows of BLOCK values (at a stride of ROW), the road buffer, the
sub-steps with the loop over envs innermost (SIMD; one compiled integrator per damper
specialisation, ``stepper``), the results copied back row by row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit, prange, types, uintp
from numba.extending import intrinsic

from . import _rng
from ._atomic import fetch_add
from ._fma import fma
from .dampers.core import GENERIC, VARIANTS, rhs_of, specialised, stage_of
from .roads import iso8608
from .roads.registry import CODES as ROAD_CODES
from .roads.core import ROAD_WIDTH, filter_gains, filter_index, filter_input, initial_filter_state, road_eval
from .roads.core import COMPONENT, PASS_ROWS, fill_at, fill_noise, fill_sampled_block, fill_sines, fill_window
from .roads.core import sampled_spans_two

# ---- state block
S_ZS, S_ZU, S_DZS, S_DZU, S_D0, S_D1, S_U, S_ZR, S_EROAD, S_EVISC, S_EMR, S_K = range(12)
# constants of the episode, set by init_row: the road filter's pole a, gain g, exp(-a h/2) and
# exp(-a h) (a = 1, g = 0 without a filter), and exp(-eta h/2) of the current driver (0: none)
S_FA, S_FG, S_FE1, S_FE2, S_EH = range(12, 17)
# the ISO 2631-1 W_k filter of the body acceleration (``C_WK``: only when a config uses it): the
# states of its four second-order sections (transposed direct form II, as scipy's sosfilt), its
# latest output a_w, and the episode's sums of a_w^2 and of the squared dynamic tyre load ratio
# (F_t / static load)^2 over every sample (t = 0 and each sub-step's end)
S_WK = 17
N_WK_SECTIONS = 4
S_AW = S_WK + 2 * N_WK_SECTIONS
S_AW2, S_FT2 = S_AW + 1, S_AW + 2
N_STATE = S_FT2 + 1
# ---- plant block (vehicle + core options)
# (P_IMS, P_IMU: 1/m_s and 1/m_u, so that the integrator multiplies instead of dividing)
P_MS, P_MU, P_KS, P_KU, P_CS, P_CU, P_G, P_LIFTOFF, P_STOP, P_KSTOP, P_WIRING, P_ETA, P_IMS, P_IMU = range(14)
N_PLANT = 14
WIRING_RELATIVE = 0
WIRING_SPRUNG = 1
N_DAMPER = 14
# ---- episode block
E_KEY, E_STEP, E_NEEDS_RESET, E_STATUS = range(4)
N_EPISODE = 4
# ---- road digest: constants of the episode's road, set by init_row and read by ``_begin_block``
# straight from W (not copied into the block scratch): the filter draws' key (-1 without a
# filter), and a window (t_lo, t_hi) of times outside which the road's other components add
# nothing (``roads.core.fill_window``)
D_FKEY, D_TLO, D_THI = range(3)
N_DIGEST = 3

O_STATE = 0
O_PLANT = O_STATE + N_STATE
O_DAMPER = O_PLANT + N_PLANT
O_ROAD = O_DAMPER + N_DAMPER
O_EPISODE = O_ROAD + ROAD_WIDTH
SPEC_WIDTH = N_PLANT + N_DAMPER + ROAD_WIDTH + N_EPISODE
O_SPEC = O_PLANT
O_DIGEST = O_EPISODE + N_EPISODE
O_PENDING = O_DIGEST + N_DIGEST
WIDTH = O_PENDING + SPEC_WIDTH

# ---- signals (one row per signal, computed at the end of every control step). The step info's
# default keys (config.DEFAULT_INFO_KEYS) come first: the vector env hands out an info's rows as
# views of a prefix of its signal array when they are one (``vector_env``)
SIGNALS: tuple[str, ...] = (
    "z_s", "dz_s", "z_u", "dz_u", "ddz_s", "voltage", "road", "force", "tyre_force", "t", "ddz_u", "travel",
    "dtravel", "contact_force", "droad", "damper_state_0", "damper_state_1", "e_road", "e_visc", "e_mr",
    "e_stored", "voltage_cmd", "a_w", "a_w_rms", "tyre_load_rms",
)
SIG = {name: i for i, name in enumerate(SIGNALS)}
N_SIG = len(SIGNALS)
(G_ZS, G_DZS, G_ZU, G_DZU, G_DDZS, G_VOLT, G_ROAD, G_FORCE, G_TYRE, G_T, G_DDZU, G_TRAVEL, G_DTRAVEL, G_CONTACT,
 G_DROAD, G_D0, G_D1, G_EROAD, G_EVISC, G_EMR, G_ESTORED, G_VCMD, G_AW, G_AWRMS, G_TLRMS) = range(N_SIG)
#: the signals of the W_k filter (zero unless the config runs it, ``C_WK``)
WK_SIGNALS: tuple[str, ...] = ("a_w", "a_w_rms", "tyre_load_rms")

# ---- config vector (shared by the batch)
(C_NSUB, C_H, C_MAXSTEPS, C_VMAX, C_NORMACT, C_WZ, C_ZREF, C_WA, C_AREF, C_WTRAVEL, C_TRAVEL_LIM, C_WVOLT,
 C_AUTORESET, C_NOBS, C_UNIFORM) = range(15)
C_OBS = 16
K_MAX = 32
# (obs index, noise std, low, high), then the W_k filter: on/off, its sections' coefficients
# (b0, b1, b2, a1, a2 each, at the sub-step rate: ``metrics.wk_sos``), and the reward's weights of
# a_w^2 and of the squared dynamic tyre load ratio
C_WK = C_OBS + 4 * K_MAX
C_WK_SOS = C_WK + 1
C_WAW, C_WTYRE, C_TYRE_REF = range(C_WK_SOS + 5 * N_WK_SECTIONS, C_WK_SOS + 5 * N_WK_SECTIONS + 3)
C_WIDTH = C_TYRE_REF + 1
# (the begin phase's road passes use a block's observation scratch, K_MAX rows: ``_begin_block``)
assert PASS_ROWS <= K_MAX
AUTORESET_NONE, AUTORESET_NEXT, AUTORESET_SAME = 0, 1, 2

# ---- outputs (one row each)
OUT_REWARD, OUT_TERMINATED, OUT_TRUNCATED, OUT_RESET, OUT_STATUS = range(5)
N_OUT = 5
# ---- the batch step's bool flags ``flags`` (N_FLAG + m, N), one row each: its terminated and
# truncated outputs and the tyre's lift-off (contact force <= 0) at the end of the step, as the
# vector env hands them out, then m rows of True (the masks of the vector env's step info)
FLAG_TERMINATED, FLAG_TRUNCATED, FLAG_LIFT_OFF = range(3)
N_FLAG = 3
STATUS_OK, STATUS_NONFINITE = 0, 1
#: |z_s| + |z_u| [m] or |z_s'| + |z_u'| [m/s] beyond which the integration counts as diverged
DIVERGED = 1.0e4


@njit(cache=True, inline="always")
def plant_rhs_of(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa, full=True):
    """Eq. (2) with U_c = fa - F_mr: the MR force enters the sprung mass with a minus sign and the
    unsprung mass with a plus (U_c = 0 and no damper gives eq. (1)). ``variant`` is the damper
    model's kernel variant, a compile-time constant (``dampers.core.rhs_of``; GENERIC dispatches
    on the row's model code). ``full=False`` (a
    compile-time constant) leaves out the sprung wiring, the end stops and tyre lift-off: the
    same values for a plain plant (``plain_plant``), with less code.

    Returns (z_s'', z_u'', s0', s1', F_mr, tyre force, road power, viscous power, MR power).
    """
    x = zs - zu
    v = dzs - dzu
    sprung = full and P[P_WIRING] == WIRING_SPRUNG
    F, ds0, ds1 = rhs_of(variant, D, zs if sprung else x, dzs if sprung else v, u, s0, s1)
    # (F last: the damper force is the latest term in an RK4 stage, so it takes one addition)
    fs = F + (fma(P[P_KS], x, P[P_CS] * v) - fa)
    if full:
        trav = P[P_STOP]
        if x > trav:
            fs += P[P_KSTOP] * (x - trav)
        elif x < -trav:
            fs += P[P_KSTOP] * (x + trav)
    vt = dr - dzu
    fk = P[P_KU] * (r - zu)
    ft = fma(P[P_CU], vt, fk)
    if full and P[P_LIFTOFF] != 0.0:
        fmin = -(P[P_MS] + P[P_MU]) * P[P_G]
        if ft < fmin:
            ft = fmin
        if fk < fmin:
            fk = fmin
    # the tyre absorbs ft (r' - z_u'); the part that is not the rate of its stored energy
    # (_stored_energy) is dissipated: c_u (r' - z_u')^2 in contact
    pv = P[P_CS] * v * v + (ft - fk) * vt
    return -fs * P[P_IMS], (fs + ft) * P[P_IMU], ds0, ds1, F, ft, ft * dr, pv, F * v


@njit(cache=True, error_model="numpy")
def _plant_rhs_stage(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa, full):
    """``plant_rhs_of`` as a function of its own, for the integrator's four RK4 stages. Its
    arguments there are scalars and tuples (no reference counts), so LLVM inlines it into the SIMD
    loop all the same, while numba infers its types once instead of at four call sites of every
    integrator (~40 % of an integrator's compilation; the loop measured as fast or faster)."""
    return plant_rhs_of(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa, full)


@njit(cache=True, inline="always")
def plant_rhs(P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa):
    """``plant_rhs_of`` for any damper model (dispatch on D[0])."""
    return plant_rhs_of(GENERIC, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa)


@njit(cache=True, inline="always")
def _damper_x(P, zs, zu, full=True):
    if full and P[P_WIRING] == WIRING_SPRUNG:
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


@njit(cache=True, inline="always")
def _signals_at(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, t, er, ev, em, v_cmd, out, base, stride):
    """Every signal at the given state and road value into ``out[base + g stride]`` (g = the
    signal's index: a signal row with base 0, stride 1, or a scratch column); returns z_s''."""
    a_s, a_u, _, _, F, ft, _, _, _ = plant_rhs_of(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, 0.0)
    out[uintp(base + G_ZS * stride)] = zs
    out[uintp(base + G_DZS * stride)] = dzs
    out[uintp(base + G_ZU * stride)] = zu
    out[uintp(base + G_DZU * stride)] = dzu
    out[uintp(base + G_DDZS * stride)] = a_s
    out[uintp(base + G_DDZU * stride)] = a_u
    out[uintp(base + G_TRAVEL * stride)] = zs - zu
    out[uintp(base + G_DTRAVEL * stride)] = dzs - dzu
    out[uintp(base + G_VOLT * stride)] = u
    out[uintp(base + G_ROAD * stride)] = r
    out[uintp(base + G_DROAD * stride)] = dr
    out[uintp(base + G_FORCE * stride)] = F
    out[uintp(base + G_TYRE * stride)] = ft
    out[uintp(base + G_CONTACT * stride)] = (P[P_MS] + P[P_MU]) * P[P_G] + ft
    out[uintp(base + G_D0 * stride)] = s0
    out[uintp(base + G_D1 * stride)] = s1
    out[uintp(base + G_T * stride)] = t
    out[uintp(base + G_EROAD * stride)] = er
    out[uintp(base + G_EVISC * stride)] = ev
    out[uintp(base + G_EMR * stride)] = em
    out[uintp(base + G_ESTORED * stride)] = _stored_energy(P, zs, zu, dzs, dzu, r)
    out[uintp(base + G_VCMD * stride)] = v_cmd
    # (the W_k signals: written by the integrator's W_k form where a config runs it)
    out[uintp(base + G_AW * stride)] = 0.0
    out[uintp(base + G_AWRMS * stride)] = 0.0
    out[uintp(base + G_TLRMS * stride)] = 0.0
    return a_s


@njit(cache=True, inline="always")
def load_ratio(P, ft):
    """The dynamic tyre load ratio F_t / ((m_s + m_u) g) of plant P (0 without a static load: g = 0)."""
    w = (P[P_MS] + P[P_MU]) * P[P_G]
    return ft / w if w > 0.0 else 0.0


@njit(cache=True, inline="always")
def _wk_signals(aw, aw2, ft2, n_samples, out, base, stride):
    """The W_k signals (a_w, its r.m.s. and that of the dynamic tyre load ratio over the episode's
    n_samples samples so far) into ``out[base + g stride]``."""
    out[uintp(base + G_AW * stride)] = aw
    out[uintp(base + G_AWRMS * stride)] = math.sqrt(aw2 / n_samples)
    out[uintp(base + G_TLRMS * stride)] = math.sqrt(ft2 / n_samples)


@njit(cache=True)
def _signals(Wi, h, v_cmd, sig):
    """Fill ``sig`` with every signal at the row's current state (the road as it starts the
    row's next sub-step)."""
    P = Wi[O_PLANT:O_PLANT + N_PLANT]
    D = Wi[O_DAMPER:O_DAMPER + N_DAMPER]
    R = Wi[O_ROAD:O_ROAD + ROAD_WIDTH]
    k = Wi[S_K]
    t = k * h
    a, g = filter_gains(R)
    gw = filter_input(R, g, int(k), 1.0 / math.sqrt(h))
    r, dr = road_eval(R, t, Wi[S_ZR], a, gw, 1.0, t + 0.5 * h)
    a_s = _signals_at(GENERIC, P, D, Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU], Wi[S_D0], Wi[S_D1], Wi[S_U], r,
                      dr, t, Wi[S_EROAD], Wi[S_EVISC], Wi[S_EMR], v_cmd, sig, 0, 1)
    _wk_signals(Wi[S_AW], Wi[S_AW2], Wi[S_FT2], k + 1.0, sig, 0, 1)
    return a_s


# ---- the block integrator
#: envs integrated together: the sub-step loop runs over a block of envs held as rows of BLOCK
#: values (structure of arrays, so the compiler vectorises the loop over envs)
BLOCK = 64
#: the row stride of the block scratch (X, RB, OB), in float64s: wider than BLOCK, so that the
#: rows of one env's column fall into different L1 cache sets (at 64, a power of two, they
#: share a few sets and evict each other; docs/performance.md)
ROW = 72
# rows of the block scratch X: the first N_COPY rows mirror W's state, plant and damper rows
# (copied in and out as whole rows), then per-step working rows and the end-of-step signals
X_ZS, X_ZU, X_DZS, X_DZU, X_S0, X_S1, X_U, X_ZR, X_ER, X_EV, X_EM, X_K = (S_ZS, S_ZU, S_DZS, S_DZU, S_D0, S_D1,
                                                                      S_U, S_ZR, S_EROAD, S_EVISC, S_EMR, S_K)
X_FA, X_FG, X_FE1, X_FE2, X_EH = S_FA, S_FG, S_FE1, S_FE2, S_EH
X_WK, X_AW, X_AW2, X_FT2 = S_WK, S_AW, S_AW2, S_FT2
X_P = O_PLANT  # plant parameters
X_D = O_DAMPER  # damper parameters
N_COPY = O_ROAD
# per step: sums of z_s^2 and z_s''^2, commanded voltage, time at the end, episode key and step
# count, finite flag, NEXT_STEP restart flag, sums of a_w^2 and of the squared tyre load ratio
(X_Z2, X_A2, X_V, X_T, X_KEY, X_STEP, X_OK, X_RS, X_AWS, X_FTS) = range(N_COPY, N_COPY + 10)
X_G = N_COPY + 10  # the signals at the end of the step
N_X = X_G + N_SIG
#: road buffer rows per sub-step: (r, r') at its start, middle and end
RB_ROWS = 6
#: the road component kinds with block passes of their own in ``_begin_block``
_ROAD_SINE, _ROAD_GAUSS, _ROAD_UNIFORM = ROAD_CODES["sine"], ROAD_CODES["gauss_noise"], ROAD_CODES["uniform_noise"]


@njit(cache=True, inline="always")
def _x(row, ii):
    """Index of env ii's value in scratch row ``row`` (rows ROW apart; unsigned: no
    negative-index wraparound, which would keep the compiler from vectorising)."""
    return uintp(row * ROW + ii)


@njit(cache=True, inline="always")
def _plant_of(X, ii):
    b = X_P
    return (X[_x(b, ii)], X[_x(b + 1, ii)], X[_x(b + 2, ii)], X[_x(b + 3, ii)], X[_x(b + 4, ii)],
            X[_x(b + 5, ii)], X[_x(b + 6, ii)], X[_x(b + 7, ii)], X[_x(b + 8, ii)], X[_x(b + 9, ii)],
            X[_x(b + 10, ii)], X[_x(b + 11, ii)], X[_x(b + 12, ii)], X[_x(b + 13, ii)])


@njit(cache=True, inline="always")
def _damper_of(X, ii, variant):
    b = X_D
    p = (X[_x(b, ii)], X[_x(b + 1, ii)], X[_x(b + 2, ii)], X[_x(b + 3, ii)], X[_x(b + 4, ii)], X[_x(b + 5, ii)],
         X[_x(b + 6, ii)], X[_x(b + 7, ii)], X[_x(b + 8, ii)], X[_x(b + 9, ii)], X[_x(b + 10, ii)],
         X[_x(b + 11, ii)], X[_x(b + 12, ii)], X[_x(b + 13, ii)])
    return specialised(variant, p)


@njit(cache=True, inline="always")
def _twice_added(s0, s1, s2, s3, k0, k1, k2, k3):
    """(s_i + 2 k_i): the running RK4 sums k1 + 2 k2 + 2 k3 + k4 of four quantities, after stage
    2 or 3 (``_integrate``)."""
    return s0 + 2.0 * k0, s1 + 2.0 * k1, s2 + 2.0 * k2, s3 + 2.0 * k3


@njit(cache=True, inline="always")
def _integrate(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC):
    """RK4 sub-steps j0 .. j1 - 1 of the control step for the nb envs of a block, the commanded
    voltage held; the road comes from the road buffer. The loop over envs is innermost and
    branch-light, so that it compiles to SIMD code. Accumulates z_s^2 and z_s''^2 at the
    sub-step ends; after the last sub-step also every signal (rows X_G). ``variant`` (the
    damper model's kernel variant, ``dampers.core``) is a compile-time constant of the caller, and so are
    ``lean``: the lean loop (``batch.lean``) leaves out the energy integrals (X_ER/EV/EM stay 0)
    and the plant's sprung wiring, end stops and lift-off (``plant_rhs_of(..., full=False)``);
    and ``uniform``: every env of the batch has the same plant and damper parameters
    (``batch.uniform``), read once from the block's first column (``_begin_block`` copies only
    that one) instead of per env: values outside the loop, which take no vector loads and
    fewer registers (the same arithmetic, so the same values bit for bit); and ``wk``: the W_k
    filter of the body acceleration (coefficients ``WKC``, ``_wk_coefficients``) fed the
    acceleration at the end of every sub-step (one more evaluation of the plant, the values the
    recorded signals have), with the sums of a_w^2 and of the squared tyre load ratio, and at the
    end of the step the W_k signals (rows X_G). The stage updates and
    sums are written-out fused multiply-adds (``_fma.fma``: one rounding, the same values in the
    SIMD body and the scalar remainder, in every loop form)."""
    hh = 0.5 * h
    w = h / 6.0
    PU = _plant_of(X, 0)
    DU = _damper_of(X, 0, variant)
    for j in range(j0, j1):
        m = RB_ROWS * j
        # z_s^2 and z_s''^2 are summed at the start of every sub-step but the first (the end's
        # terms follow the loop): times c = 0 or 1 rather than under a branch, whose store LLVM
        # makes a masked store (slow on AMD); with c = 1 the product is exact, the same sums
        c = 1.0 if j > 0 else 0.0
        for ii in range(nb):
            P = PU if uniform else _plant_of(X, ii)
            D = DU if uniform else _damper_of(X, ii, variant)
            zs, zu, dzs, dzu = X[_x(X_ZS, ii)], X[_x(X_ZU, ii)], X[_x(X_DZS, ii)], X[_x(X_DZU, ii)]
            s0, s1, u = X[_x(X_S0, ii)], X[_x(X_S1, ii)], X[_x(X_U, ii)]
            v_cmd, eh = X[_x(X_V, ii)], X[_x(X_EH, ii)]
            r0, dr0 = RB[_x(m, ii)], RB[_x(m + 1, ii)]
            r1, dr1 = RB[_x(m + 2, ii)], RB[_x(m + 3, ii)]
            r2, dr2 = RB[_x(m + 4, ii)], RB[_x(m + 5, ii)]
            # the current driver u' = -eta (u - v), exact at the stage times (eh = exp(-eta h/2))
            u1 = v_cmd + (u - v_cmd) * eh
            u2 = v_cmd + (u1 - v_cmd) * eh
            x0 = _damper_x(P, zs, zu, not lean)
            # the four RK4 stages, written out; the weighted sums of the stage values
            # (k1 + 2 k2 + 2 k3 + k4) accumulated as each stage ends, in the order the written-out
            # sum adds them (the same values), so that a stage's values are dead after it
            a1s, a1u, q10, q11, _, _, p1r, p1v, p1m = _plant_rhs_stage(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r0, dr0, 0.0, not lean)
            X[_x(X_Z2, ii)] = fma(zs, zs * c, X[_x(X_Z2, ii)])
            X[_x(X_A2, ii)] = fma(a1s, a1s * c, X[_x(X_A2, ii)])
            zs2 = fma(hh, dzs, zs)
            zu2 = fma(hh, dzu, zu)
            vs2 = fma(hh, a1s, dzs)
            vu2 = fma(hh, a1u, dzu)
            s02 = fma(hh, q10, s0)
            s12 = stage_of(variant, D, fma(hh, q11, s1), _damper_x(P, zs2, zu2, not lean) - x0, hh * q10)
            sum_zs = dzs + 2.0 * vs2
            sum_zu = dzu + 2.0 * vu2
            a2s, a2u, q20, q21, _, _, p2r, p2v, p2m = _plant_rhs_stage(variant, P, D, zs2, zu2, vs2, vu2, s02, s12, u1, r1, dr1, 0.0, not lean)
            sum_vs, sum_vu, sum_q0, sum_q1 = _twice_added(a1s, a1u, q10, q11, a2s, a2u, q20, q21)
            if not lean:
                sum_pr, sum_pv, sum_pm, _ = _twice_added(p1r, p1v, p1m, 0.0, p2r, p2v, p2m, 0.0)
            zs3 = fma(hh, vs2, zs)
            zu3 = fma(hh, vu2, zu)
            vs3 = fma(hh, a2s, dzs)
            vu3 = fma(hh, a2u, dzu)
            s03 = fma(hh, q20, s0)
            s13 = stage_of(variant, D, fma(hh, q21, s1), _damper_x(P, zs3, zu3, not lean) - x0, hh * q20)
            sum_zs = sum_zs + 2.0 * vs3
            sum_zu = sum_zu + 2.0 * vu3
            a3s, a3u, q30, q31, _, _, p3r, p3v, p3m = _plant_rhs_stage(variant, P, D, zs3, zu3, vs3, vu3, s03, s13, u1, r1, dr1, 0.0, not lean)
            sum_vs, sum_vu, sum_q0, sum_q1 = _twice_added(sum_vs, sum_vu, sum_q0, sum_q1, a3s, a3u, q30, q31)
            if not lean:
                sum_pr, sum_pv, sum_pm, _ = _twice_added(sum_pr, sum_pv, sum_pm, 0.0, p3r, p3v, p3m, 0.0)
            zs4 = fma(h, vs3, zs)
            zu4 = fma(h, vu3, zu)
            vs4 = fma(h, a3s, dzs)
            vu4 = fma(h, a3u, dzu)
            s04 = fma(h, q30, s0)
            s14 = stage_of(variant, D, fma(h, q31, s1), _damper_x(P, zs4, zu4, not lean) - x0, h * q30)
            zs_n = fma(w, sum_zs + vs4, zs)
            zu_n = fma(w, sum_zu + vu4, zu)
            a4s, a4u, q40, q41, _, _, p4r, p4v, p4m = _plant_rhs_stage(variant, P, D, zs4, zu4, vs4, vu4, s04, s14, u2, r2, dr2, 0.0, not lean)
            X[_x(X_ZS, ii)] = zs_n
            X[_x(X_ZU, ii)] = zu_n
            dzs_n = fma(w, sum_vs + a4s, dzs)
            dzu_n = fma(w, sum_vu + a4u, dzu)
            X[_x(X_DZS, ii)] = dzs_n
            X[_x(X_DZU, ii)] = dzu_n
            ds0 = w * (sum_q0 + q40)
            s1_n = stage_of(variant, D, fma(w, sum_q1 + q41, s1), _damper_x(P, zs_n, zu_n, not lean) - x0, ds0)
            X[_x(X_S1, ii)] = s1_n
            X[_x(X_S0, ii)] = s0 + ds0
            if wk:
                ae, _, _, _, _, fte, _, _, _ = _plant_rhs_stage(variant, P, D, zs_n, zu_n, dzs_n, dzu_n, s0 + ds0, s1_n,
                                                                 u2, r2, dr2, 0.0, not lean)
                aw = _wk_push(WKC, X, X_WK * ROW + ii, ROW, ae)
                rho = load_ratio(P, fte)
                X[_x(X_AW, ii)] = aw
                X[_x(X_AW2, ii)] = fma(aw, aw, X[_x(X_AW2, ii)])
                X[_x(X_FT2, ii)] = fma(rho, rho, X[_x(X_FT2, ii)])
                X[_x(X_AWS, ii)] = fma(aw, aw, X[_x(X_AWS, ii)])
                X[_x(X_FTS, ii)] = fma(rho, rho, X[_x(X_FTS, ii)])
            if not lean:
                X[_x(X_ER, ii)] = fma(w, sum_pr + p4r, X[_x(X_ER, ii)])
                X[_x(X_EV, ii)] = fma(w, sum_pv + p4v, X[_x(X_EV, ii)])
                X[_x(X_EM, ii)] = fma(w, sum_pm + p4m, X[_x(X_EM, ii)])
            X[_x(X_U, ii)] = u2
    if j1 < n_sub:
        return
    # the signals at the end of the step (a_end = z_s'' there) and the last terms of the sums
    m = RB_ROWS * (n_sub - 1)
    for ii in range(nb):
        P = PU if uniform else _plant_of(X, ii)
        D = DU if uniform else _damper_of(X, ii, variant)
        zs = X[_x(X_ZS, ii)]
        a_end = _signals_at(variant, P, D, zs, X[_x(X_ZU, ii)], X[_x(X_DZS, ii)], X[_x(X_DZU, ii)], X[_x(X_S0, ii)],
                            X[_x(X_S1, ii)], X[_x(X_U, ii)], RB[_x(m + 4, ii)], RB[_x(m + 5, ii)], X[_x(X_T, ii)],
                            X[_x(X_ER, ii)], X[_x(X_EV, ii)], X[_x(X_EM, ii)], X[_x(X_V, ii)], X, X_G * ROW + ii,
                            ROW)
        X[_x(X_Z2, ii)] = fma(zs, zs, X[_x(X_Z2, ii)])
        X[_x(X_A2, ii)] = fma(a_end, a_end, X[_x(X_A2, ii)])
        if wk:
            # samples so far: t = 0 and the end of each of the episode's sub-steps
            _wk_signals(X[_x(X_AW, ii)], X[_x(X_AW2, ii)], X[_x(X_FT2, ii)], X[_x(X_K, ii)] + (n_sub + 1.0), X,
                        X_G * ROW + ii, ROW)


# one compiled integrator per damper specialisation: a function of its own, compiled for each
# constant variant (with ``lean``, ``uniform`` and ``wk``), so that its arrays are plain arguments
# (no reference counting in the loop), and with numpy's error model (a division raises no
# exception: the divergence test catches inf/nan); either would stop SIMD. Each compiled loop holds
# one model's and one form's arithmetic only.
@njit(cache=True, error_model="numpy")
def _integrate_variant(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC):
    """The integrator of ``variant``, full or ``lean``, with per-env or ``uniform`` parameters,
    with or without the W_k filter (``wk``, coefficients ``WKC``): ``_integrate`` with the four
    constants (a stepper's closure values)."""
    _integrate(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, WKC)


def integrator(variant: int, lean: bool, uniform: bool, wk: bool = False):
    """A compiled ``f(X, RB, nb, j0, j1, n_sub, h, C)``: the steppers' integrator of ``variant``,
    full or ``lean``, with per-env or ``uniform`` parameters, with or without the W_k filter (its
    coefficients from the config vector C), callable from Python (benchmarks, tests)."""
    variant, lean, uniform, wk = int(variant), bool(lean), bool(uniform), bool(wk)

    @njit(cache=True)
    def integrate(X, RB, nb, j0, j1, n_sub, h, C):
        _integrate_variant(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, wk, _wk_coefficients(C))

    return integrate


@njit(cache=True)
def _record(X, RB, nb, j, k0, h, b0, rec, uniform, wk):
    """Signals after sub-step j of every env of the block into ``rec`` (record mode), those of
    the W_k filter where the config runs it (``wk``: the integrator's W_k form has fed it the sub-step)."""
    m = RB_ROWS * j
    for ii in range(nb):
        if X[_x(X_RS, ii)] != 0.0:
            continue
        P = _plant_of(X, 0 if uniform else ii)
        D = _damper_of(X, 0 if uniform else ii, GENERIC)
        _signals_at(GENERIC, P, D, X[_x(X_ZS, ii)], X[_x(X_ZU, ii)], X[_x(X_DZS, ii)], X[_x(X_DZU, ii)],
                    X[_x(X_S0, ii)], X[_x(X_S1, ii)], X[_x(X_U, ii)], RB[_x(m + 4, ii)], RB[_x(m + 5, ii)],
                    (k0[ii] + j + 1) * h, X[_x(X_ER, ii)], X[_x(X_EV, ii)], X[_x(X_EM, ii)], X[_x(X_V, ii)],
                    rec[b0 + ii, j], 0, 1)
        if wk:
            _wk_signals(X[_x(X_AW, ii)], X[_x(X_AW2, ii)], X[_x(X_FT2, ii)], k0[ii] + j + 2.0, rec[b0 + ii, j], 0, 1)


@njit(cache=True, inline="always")
def _wk_coefficients(C):
    """The W_k filter's section coefficients from the config vector, as values (a tuple of
    N_WK_SECTIONS (b0, b1, b2, a1, a2)): read once, outside a loop over envs."""
    c = C_WK_SOS
    return ((C[c], C[c + 1], C[c + 2], C[c + 3], C[c + 4]), (C[c + 5], C[c + 6], C[c + 7], C[c + 8], C[c + 9]),
            (C[c + 10], C[c + 11], C[c + 12], C[c + 13], C[c + 14]),
            (C[c + 15], C[c + 16], C[c + 17], C[c + 18], C[c + 19]))


@njit(cache=True, inline="always")
def _wk_push(coef, S, o, stride, x):
    """One sample x through the W_k filter (``_wk_coefficients``) whose section states are
    S[o + q stride], q < 2 N_WK_SECTIONS (transposed direct form II per section, as
    ``scipy.signal.sosfilt``): returns the filtered sample a_w."""
    for q in range(N_WK_SECTIONS):
        b0, b1, b2, a1, a2 = coef[q]
        s1 = uintp(o + 2 * q * stride)
        s2 = uintp(o + (2 * q + 1) * stride)
        y = b0 * x + S[s1]
        S[s1] = b1 * x - a1 * y + S[s2]
        S[s2] = b2 * x - a2 * y
        x = y
    return x


@njit(cache=True, inline="always")
def _finite(X, ii):
    """Divergence test: a non-finite state, a state beyond DIVERGED, or an overflowing
    acceleration."""
    zs, zu, dzs, dzu = X[_x(X_ZS, ii)], X[_x(X_ZU, ii)], X[_x(X_DZS, ii)], X[_x(X_DZU, ii)]
    total = (zs + zu + dzs + dzu + X[_x(X_S0, ii)] + X[_x(X_S1, ii)] + X[_x(X_ER, ii)] + X[_x(X_EV, ii)]
             + X[_x(X_EM, ii)] + X[_x(X_A2, ii)])
    if not math.isfinite(total):
        return False
    return abs(zs) + abs(zu) < DIVERGED and abs(dzs) + abs(dzu) < DIVERGED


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
    _signals(Wi, h, 0.0, sig)
    if C[C_WK] != 0.0:
        P = Wi[O_PLANT:O_PLANT + N_PLANT]
        aw = _wk_push(_wk_coefficients(C), Wi, S_WK, 1, sig[G_DDZS])
        q = load_ratio(P, sig[G_TYRE])
        Wi[S_AW], Wi[S_AW2], Wi[S_FT2] = aw, aw * aw, q * q
        _wk_signals(aw, aw * aw, q * q, 1.0, sig, 0, 1)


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
def _obs_block(X, C, nb, OB):
    """The observations of the nb envs of a block from their signals (rows X_G) into OB (rows of
    BLOCK values), one SIMD loop over the envs per observed signal."""
    for j in range(int(C[C_NOBS])):
        g = X_G + int(C[C_OBS + j])
        if C[C_OBS + K_MAX + j] > 0.0:
            for ii in range(nb):
                OB[_x(j, ii)] = _obs_value(C, j, X[_x(g, ii)], X[_x(X_KEY, ii)], int(X[_x(X_STEP, ii)]))
        else:  # no sensor noise on this signal: the same values without the draw in the loop
            lo = C[C_OBS + 2 * K_MAX + j]
            hi = C[C_OBS + 3 * K_MAX + j]
            for ii in range(nb):
                OB[_x(j, ii)] = _clip(X[_x(g, ii)], lo, hi)


@njit(cache=True, inline="always")
def _load_pending(Wi):
    for j in range(SPEC_WIDTH):
        Wi[O_SPEC + j] = Wi[O_PENDING + j]


@njit(cache=True, inline="always")
def _restart(W, i, C, obs, sig, out):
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
def _reward_terms(C):
    """The reward's constants from the config vector, read once per block (``_reward_of``)."""
    return (C[C_WZ], C[C_ZREF], C[C_WA], C[C_AREF], C[C_WTRAVEL], C[C_TRAVEL_LIM], C[C_WVOLT], C[C_VMAX], C[C_WAW],
            C[C_WTYRE], C[C_TYRE_REF])


@njit(cache=True, inline="always")
def _reward_of(terms, mz, ma, travel, v, maw, mft):
    """The step's reward from the mean z_s^2 and z_s''^2 over its sub-steps, the suspension
    travel and the commanded voltage at its end, and the means of a_w^2 and of the squared tyre
    load ratio over its sub-steps (the W_k pass's; the Rewards table of ``QuarterCarMREnv``), with
    the constants ``terms`` (``_reward_terms``): values, not reads of the config vector, so that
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
def _reward(C, mz, ma, travel, v, maw, mft):
    """``_reward_of`` with the constants of the config vector C."""
    return _reward_of(_reward_terms(C), mz, ma, travel, v, maw, mft)


@njit(cache=True)
def _same_step_restart(W, i, C, obs, sig, out, final_obs, final_sig):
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


@njit(cache=True, inline="always")
def _at(row, n, i):
    """Flat index of env i's value in row ``row`` of a (rows, n) batch array (unsigned, as ``_x``)."""
    return uintp(row * n + i)


#: row stride of the block's filter draws NZ: one column more than envs, for a column of zeros
NZ_STRIDE = BLOCK + 1


@njit(cache=True, inline="always")
def _stage_draws(RB, NZ, NC, nb, n_sub):
    """Each env's filter draw of sub-step j (column NC[ii] of NZ) into its own column of road
    buffer row RB_ROWS j + 5, where ``_road_filtered`` reads it in order: one indexed pass here
    instead of an indexed read in that loop, which would keep it from vectorising."""
    for j in range(n_sub):
        b = RB_ROWS * j + 5
        for ii in range(nb):
            RB[_x(b, ii)] = NZ[uintp(j * NZ_STRIDE + NC[ii])]


@njit(cache=True, inline="always")
def _road_filtered(X, RB, nb, n_sub, inv_sqrt_h):
    """(r, r') of the envs' filtered-noise road components at the RK4 stage times, written to
    the road buffer (``roads.core.fill_at`` for one env; envs without a filter get zeros), and
    the filter state advanced over the control step: one SIMD loop over the envs per sub-step.
    The draws are staged in row RB_ROWS j + 5 (``_stage_draws``), overwritten here by r'."""
    for j in range(n_sub):
        b = RB_ROWS * j
        for ii in range(nb):
            a = X[_x(X_FA, ii)]
            zr = X[_x(X_ZR, ii)]
            gw = X[_x(X_FG, ii)] * RB[_x(b + 5, ii)] * inv_sqrt_h
            r0, d0, r1, d1, zr, d2 = iso8608.filtered_substep(zr, a, gw, X[_x(X_FE1, ii)], X[_x(X_FE2, ii)])
            RB[_x(b, ii)] = r0
            RB[_x(b + 1, ii)] = d0
            RB[_x(b + 2, ii)] = r1
            RB[_x(b + 3, ii)] = d1
            RB[_x(b + 4, ii)] = zr
            RB[_x(b + 5, ii)] = d2
            X[_x(X_ZR, ii)] = zr


@njit(cache=True, inline="always")
def _copy_rows(dst, d0, d_row, d_env, src, s0, s_row, rows, nb):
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


@njit(cache=True, error_model="numpy")
def _begin_block(W, C, actions, b0, nb, X, RB, RR, K0, KF, NC, NZ, KEY, SB):
    """Start a control step for envs b0 .. b0 + nb - 1 (nb <= BLOCK): their state and
    parameters into the block scratch (whole rows: W holds one row per variable), the mapped
    and clipped actions, the NEXT_STEP restart flags (row X_RS: those envs are integrated with
    the others and their results dropped, ``_end_block``), the sub-step counters K0, the
    road-filter draws of the envs whose road has a filter (their keys KEY and counters KF, the
    draws of env ii in column NC[ii] of NZ) and the road buffer RB. KF then lists the envs whose
    road has a component to fill per env in this step (by the road digest's window), and RR
    receives their road rows, one after the other (the m-th's at RR[m ROAD_WIDTH:]): the other
    envs' road rows are not read. Their sines and their sampled noise over at most two
    segments go through SIMD passes over the block (``roads.core.fill_sines``,
    ``fill_sampled_block``, with the scratch SB: the block's OB, which only ``_end_block``
    uses), the other components through ``fill_at`` per env."""
    n = W.shape[1]
    Wf = _flat(W)
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    vmax = C[C_VMAX]
    norm = C[C_NORMACT] != 0.0
    next_step = int(C[C_AUTORESET]) == AUTORESET_NEXT
    # (the W_k filter's rows only where the config runs it)
    _copy_rows(X, 0, ROW, 1, Wf, b0, n, S_WK, nb)
    if C[C_WK] != 0.0:
        _copy_rows(X, S_WK * ROW, ROW, 1, Wf, S_WK * n + b0, n, N_STATE - S_WK, nb)
    if C[C_UNIFORM] != 0.0:  # the same parameters in every env: the first env's only
        for r in range(N_STATE, N_COPY):
            X[uintp(r * ROW)] = Wf[uintp(r * n + b0)]
    else:
        _copy_rows(X, N_STATE * ROW, ROW, 1, Wf, N_STATE * n + b0, n, N_COPY - N_STATE, nb)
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
        X[_x(X_V, ii)] = v
        X[_x(X_Z2, ii)] = 0.0
        X[_x(X_A2, ii)] = 0.0
        X[_x(X_AWS, ii)] = 0.0
        X[_x(X_FTS, ii)] = 0.0
        X[_x(X_T, ii)] = (X[_x(X_K, ii)] + n_sub) * h
        if not Wf[uintp(o_eta + ii)] > 0.0:
            X[_x(X_U, ii)] = v  # no current driver: the command applies from the start of the step
    o_reset = (O_EPISODE + E_NEEDS_RESET) * n + b0
    flag = 1.0 if next_step else 0.0
    for ii in range(nb):
        X[_x(X_RS, ii)] = flag if Wf[uintp(o_reset + ii)] != 0.0 else 0.0
    for ii in range(nb):
        K0[ii] = int(X[_x(X_K, ii)])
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
                RB[_x(r, ii)] = 0.0
    else:
        fill_noise(KEY, KF, nf, n_sub, NZ, NZ_STRIDE, SB)  # (SB: its scratch, for few envs)
        for j in range(n_sub):
            NZ[j * NZ_STRIDE + nf] = 0.0
        for ii in range(nb):
            if NC[ii] < 0:
                NC[ii] = nf
        _stage_draws(RB, NZ, NC, nb, n_sub)
        _road_filtered(X, RB, nb, n_sub, 1.0 / math.sqrt(h))
    # (the envs with a component to fill listed first, in KF, without branches: a block's envs
    # have mixed road kinds, and a branch per env on whether it needs the fill mispredicted;
    # then their road rows gathered, and filled)
    o_lo = (O_DIGEST + D_TLO) * n + b0
    o_hi = (O_DIGEST + D_THI) * n + b0
    span = n_sub * h
    n_fill = 0
    for ii in range(nb):
        t0 = K0[ii] * h
        KF[n_fill] = ii
        n_fill += 1 if (t0 + span > Wf[uintp(o_lo + ii)]) & (t0 < Wf[uintp(o_hi + ii)]) else 0
    for p in range(ROAD_WIDTH):
        o_p = (O_ROAD + p) * n + b0
        for m in range(n_fill):
            RR[uintp(m * ROAD_WIDTH + p)] = Wf[uintp(o_p + KF[m])]
    # the sines of those rows in SIMD passes (``fill_sines``, the values ``fill_at`` gives):
    # their parameters into the scratch SB, their columns into NC (free after the draws were
    # staged), their component's code in RR set to none, so that ``fill_at`` passes over them
    ns = 0
    for m in range(n_fill):
        for o in (0, COMPONENT):
            c = uintp(m * ROAD_WIDTH + o)
            if int(RR[c]) == _ROAD_SINE and ns < BLOCK:
                ii = KF[m]
                SB[ns] = RR[c + 1]
                SB[ROW + ns] = RR[c + 2]
                SB[2 * ROW + ns] = RR[c + 3]
                SB[3 * ROW + ns] = K0[ii] * h
                NC[ns] = ii
                RR[c] = 0.0
                ns += 1
    if ns > 0:
        fill_sines(SB, ROW, ns, h, n_sub, RB, ROW, NC)
    # likewise the sampled-noise components over at most two segments in this step
    # (``fill_sampled_block``): the Gaussian ones first, their SplitMix64 states into KEY (free
    # after the filter draws)
    Z = KEY.view(np.uint64)
    nq = 0
    ng = 0
    for code in (_ROAD_GAUSS, _ROAD_UNIFORM):
        for m in range(n_fill):
            for o in (0, COMPONENT):
                c = m * ROAD_WIDTH + o
                if int(RR[c]) == code and nq < BLOCK:
                    ii = KF[m]
                    ok, s_a = sampled_spans_two(RR, c, K0[ii], h, n_sub)
                    if ok:
                        SB[nq] = RR[c + 1]
                        SB[ROW + nq] = 1.0 / RR[c + 2]
                        SB[2 * ROW + nq] = float(K0[ii])
                        SB[3 * ROW + nq] = s_a
                        counter = 2 * (s_a >> 1) if code == _ROAD_GAUSS else s_a
                        Z[nq] = _rng.weyl(_rng.key_bits(RR[c + 3]), counter)
                        NC[nq] = ii
                        RR[c] = 0.0
                        nq += 1
        if code == _ROAD_GAUSS:
            ng = nq
    if nq > 0:
        fill_sampled_block(SB, ROW, nq, ng, Z, h, n_sub, RB, ROW, NC)
    for m in range(n_fill):
        ii = KF[m]
        fill_at(RR, m * ROAD_WIDTH, K0[ii], 0.0, h, n_sub, RB, ii, ROW, NZ, 0, True)


@njit(cache=True, error_model="numpy")
def _end_block(W, C, X, b0, nb, obs, sig, out, final_obs, final_sig, OB):
    """Finish the control step of envs b0 .. b0 + nb - 1 in whole-row passes: the divergence
    test, the state of the finite envs back into W (a diverged env keeps its last finite state),
    the signals, reward, time limit and flags, the observations (``_obs_block``); then per env
    the rare cases: a diverged env's signals at its last finite state, and the restarts."""
    n = W.shape[1]
    Wf = _flat(W)
    Sf = _flat(sig)
    Of = _flat(out)
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    mode = int(C[C_AUTORESET])
    n_bad = 0
    for ii in range(nb):
        ok = _finite(X, ii) or X[_x(X_RS, ii)] != 0.0
        X[_x(X_OK, ii)] = 1.0 if ok else 0.0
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
            Wf[uintp(base + ii)] = X[_x(r, ii)] + add if X[_x(X_OK, ii)] != 0.0 else old
    _copy_rows(Sf, b0, n, 1, X, X_G * ROW, ROW, N_SIG, nb)
    # (separate loops per written array, so that each vectorises without run-time alias checks)
    terms = _reward_terms(C)
    for ii in range(nb):
        Of[_at(OUT_REWARD, n, b0 + ii)] = _reward_of(terms, X[_x(X_Z2, ii)] / n_sub, X[_x(X_A2, ii)] / n_sub,
                                                     X[_x(X_G + G_TRAVEL, ii)], X[_x(X_V, ii)],
                                                     X[_x(X_AWS, ii)] / n_sub, X[_x(X_FTS, ii)] / n_sub)
    for ii in range(nb):
        X[_x(X_STEP, ii)] = Wf[_at(O_EPISODE + E_STEP, n, b0 + ii)] + 1.0
        X[_x(X_KEY, ii)] = Wf[_at(O_EPISODE + E_KEY, n, b0 + ii)]
    max_steps = C[C_MAXSTEPS]
    for ii in range(nb):
        ok = X[_x(X_OK, ii)] != 0.0
        truncated = ok and max_steps > 0 and X[_x(X_STEP, ii)] >= max_steps
        Of[_at(OUT_TERMINATED, n, b0 + ii)] = 0.0 if ok else 1.0
        Of[_at(OUT_TRUNCATED, n, b0 + ii)] = 1.0 if truncated else 0.0
        Of[_at(OUT_RESET, n, b0 + ii)] = 0.0
        Of[_at(OUT_STATUS, n, b0 + ii)] = STATUS_OK if ok else STATUS_NONFINITE
    next_step = mode == AUTORESET_NEXT
    n_done = 0
    for ii in range(nb):
        i = b0 + ii
        Wf[_at(O_EPISODE + E_STEP, n, i)] = X[_x(X_STEP, ii)]
        Wf[_at(O_EPISODE + E_STATUS, n, i)] = Of[_at(OUT_STATUS, n, i)]
        done = Of[_at(OUT_TERMINATED, n, i)] != 0.0 or Of[_at(OUT_TRUNCATED, n, i)] != 0.0
        n_done += 1 if done else 0
        needs = Wf[_at(O_EPISODE + E_NEEDS_RESET, n, i)]  # (a select, as the state's writeback)
        Wf[_at(O_EPISODE + E_NEEDS_RESET, n, i)] = 1.0 if done and next_step else needs
    if n_bad > 0:
        for ii in range(nb):
            if X[_x(X_OK, ii)] == 0.0:
                i = b0 + ii
                v = X[_x(X_V, ii)]
                _signals(W[:, i], h, v, sig[:, i])  # the last finite state
                for g in range(N_SIG):
                    X[_x(X_G + g, ii)] = sig[g, i]
                zs = W[S_ZS, i]
                a = sig[G_DDZS, i]
                aw = sig[G_AW, i]
                q = load_ratio(W[O_PLANT:O_PLANT + N_PLANT, i], sig[G_TYRE, i])
                out[OUT_REWARD, i] = _reward(C, zs * zs, a * a, sig[G_TRAVEL, i], v, aw * aw, q * q)
    _obs_block(X, C, nb, OB)
    n_obs = int(C[C_NOBS])
    for ii in range(nb):
        for j in range(n_obs):
            obs[b0 + ii, j] = OB[_x(j, ii)]
    if mode == AUTORESET_NEXT:
        for ii in range(nb):
            if X[_x(X_RS, ii)] != 0.0:
                _restart(W, b0 + ii, C, obs, sig, out)
    elif mode == AUTORESET_SAME and n_done > 0:
        for ii in range(nb):
            i = b0 + ii
            if out[OUT_TERMINATED, i] != 0.0 or out[OUT_TRUNCATED, i] != 0.0:
                _same_step_restart(W, i, C, obs, sig, out, final_obs, final_sig)


#: int64s between the block-claim counters of two chunks (``_claimed_blocks``): a cache line each
CLAIM_STRIDE = 8


@njit(cache=True, inline="always")
def _claimed_blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, claims, w, n_chunks, nb, n_sub,
                    variant, lean, uniform, wk):
    """Iteration w of the parallel step's loop: unless an earlier iteration found every block
    claimed, the blocks it claims, one at a time (``_atomic.fetch_add`` on the chunk's counter in
    ``claims``), from chunk w, then from the chunks after it in turn, wrapping around. With
    numba's static split of the iterations, a thread's first iteration thus runs through its
    own contiguous range of blocks and goes on into the next thread's, whose remaining blocks
    it shares: a thread that the machine's other load slows down takes fewer blocks, and in
    an even run each thread keeps its own range. Returns the counts of (auto)resets and
    terminations. (The same values whichever thread steps a block.)"""
    n_reset = 0
    n_terminated = 0
    done = n_chunks * CLAIM_STRIDE  # the count of iterations that found every block claimed
    if fetch_add(claims, done, 0) == 0:
        X, RB, RR, K0, KF, NC, NZ, KEY, OB = _scratch(n_sub)
        for q in range(n_chunks):
            c = (w + q) % n_chunks
            lo, hi = chunk_blocks(c, nb, n_chunks)
            b = lo + fetch_add(claims, c * CLAIM_STRIDE, 1)
            while b < hi:
                r, t = _blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, b, b + 1, variant,
                               lean, uniform, wk, X, RB, RR, K0, KF, NC, NZ, KEY, OB)
                n_reset += r
                n_terminated += t
                b = lo + fetch_add(claims, c * CLAIM_STRIDE, 1)
        fetch_add(claims, done, 1)
    return n_reset, n_terminated


#: chunks of contiguous blocks in the parallel step: its loop's iterations over numba's threads,
#: each starting at its own chunk (``_claimed_blocks``)
PARALLEL_CHUNKS = 16


@njit(cache=True, inline="always")
def _scratch(n_sub):
    """One block's scratch arrays: X, RB, RR, K0, KF, NC, NZ, KEY, OB (see ``_begin_block``,
    ``_end_block``)."""
    return (np.empty(N_X * ROW), np.empty(RB_ROWS * n_sub * ROW), np.empty(ROAD_WIDTH * BLOCK),
            np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK, dtype=np.int64),
            np.empty(n_sub * NZ_STRIDE), np.empty(BLOCK), np.empty(K_MAX * ROW))


@njit(cache=True, inline="always")
def _blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, lo, hi, variant, lean, uniform, wk, X, RB,
            RR, K0, KF, NC, NZ, KEY, OB):
    """Blocks lo .. hi - 1 of the batch (block b: envs b BLOCK .. (b + 1) BLOCK - 1): begin, the
    sub-steps (one at a time with their signals in record mode), end, the flags (``_flag_block``);
    in the given block scratch (``_scratch``). C[C_UNIFORM] must be ``uniform`` (``_mark``).
    Returns the blocks' counts of (auto)resets and terminations."""
    n = W.shape[1]
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    uniform_row = C[C_UNIFORM] != 0.0  # (a run-time value: _record is compiled once)
    record = rec.shape[1] == n_sub and n_sub > 0
    n_pass = n_sub if record else 1
    per = 1 if record else n_sub
    WKC = _wk_coefficients(C)
    n_reset = 0
    n_terminated = 0
    for b in range(lo, hi):
        b0 = b * BLOCK
        nb = min(BLOCK, n - b0)
        _begin_block(W, C, actions, b0, nb, X, RB, RR, K0, KF, NC, NZ, KEY, OB)
        for q in range(n_pass):
            j0 = q * per
            _integrate_variant(X, RB, nb, j0, j0 + per, n_sub, h, variant, lean, uniform, wk, WKC)
            if record:
                _record(X, RB, nb, j0, K0, h, b0, rec, uniform_row, wk)
        _end_block(W, C, X, b0, nb, obs, sig, out, final_obs, final_sig, OB)
        r, t = _flag_block(sig, out, flags, b0, nb)
        n_reset += r
        n_terminated += t
    return n_reset, n_terminated


@njit(cache=True)
def _flag_block(sig, out, flags, b0, nb):
    """The bool flags (``FLAG_*``) of envs b0 .. b0 + nb - 1 from their outputs and signals,
    just written (``_end_block``), and True in the rows after them; returns their counts of
    (auto)resets and terminations. (Not inlined: ``_flat``'s error exit would give the parallel
    step's loop body a second exit, and numba runs such a loop serially.)"""
    n = out.shape[1]
    Of = _flat(out)
    Sf = _flat(sig)
    Ff = flags.reshape(flags.size)
    n_reset = 0
    n_terminated = 0
    for ii in range(nb):
        i = b0 + ii
        terminated = Of[_at(OUT_TERMINATED, n, i)] != 0.0
        Ff[_at(FLAG_TERMINATED, n, i)] = terminated
        Ff[_at(FLAG_TRUNCATED, n, i)] = Of[_at(OUT_TRUNCATED, n, i)] != 0.0
        Ff[_at(FLAG_LIFT_OFF, n, i)] = Sf[_at(G_CONTACT, n, i)] <= 0.0
        n_terminated += 1 if terminated else 0
        n_reset += 1 if Of[_at(OUT_RESET, n, i)] != 0.0 else 0
    for r in range(N_FLAG, flags.shape[0]):
        for ii in range(nb):
            Ff[_at(r, n, b0 + ii)] = True
    return n_reset, n_terminated


@njit(cache=True)
def load_actions(src, dst):
    """dst[:] = src: a batch's actions (float32 or float64, (N,)) into the kernel's float64
    buffer. A compiled loop: right after a step's kernel call, whose threads have flushed the
    caches, it took about half the time of numpy's casting copy at N = 4096."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def non_finite(actions):
    """How many of the actions are NaN or infinite."""
    n_bad = 0
    for i in range(actions.shape[0]):
        n_bad += 0 if abs(actions[i]) < math.inf else 1
    return n_bad


@njit(cache=True, inline="always")
def n_blocks(n):
    """Blocks of BLOCK envs in a batch of n."""
    return (n + BLOCK - 1) // BLOCK


@njit(cache=True, inline="always")
def chunk_blocks(w, nb, n_chunks):
    """(lo, hi): chunk w of nb blocks split into n_chunks <= nb contiguous chunks, blocks
    lo .. hi - 1 (none empty, sizes differing by at most one)."""
    return w * nb // n_chunks, (w + 1) * nb // n_chunks


@njit(cache=True, inline="always")
def _mark(C, uniform):
    """Record in the config vector whether the step's integrator reads the parameters once
    (``uniform``), so that ``_begin_block`` copies them for the first env only: set by the
    compiled step itself, so the two always agree."""
    C[C_UNIFORM] = 1.0 if uniform else 0.0


def _make_stepper(variant: int, parallel: bool, lean: bool, uniform: bool, wk: bool = False):
    """The compiled step for one damper specialisation (``dampers.core.VARIANTS``), full or lean,
    with per-env or uniform parameters (``_integrate``): serial, or with chunks of blocks spread
    over numba's threads (``prange``). ``variant``, ``lean``, ``uniform`` and ``wk`` (the W_k
    filter) are constants of the closure, so numba compiles only the matching integrator (one
    loop per stepper) and the on-disk cache keys on their values."""
    if parallel:
        @njit(cache=True, parallel=True)
        def step_batch_parallel(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec):
            """One control step for every env of the batch, its blocks claimed by numba's threads
            (``_claimed_blocks``; see ``step_batch``)."""
            n_bad = non_finite(actions)
            if n_bad > 0:
                return n_bad, 0, 0
            nb = n_blocks(W.shape[1])
            n_chunks = min(PARALLEL_CHUNKS, nb)
            n_sub = int(C[C_NSUB])
            _mark(C, uniform)
            claims = np.zeros((n_chunks + 1) * CLAIM_STRIDE, dtype=np.int64)
            n_reset = 0
            n_terminated = 0
            for w in prange(n_chunks):
                r, t = _claimed_blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, claims, w,
                                       n_chunks, nb, n_sub, variant, lean, uniform, wk)
                n_reset += r
                n_terminated += t
            return 0, n_reset, n_terminated

        return step_batch_parallel

    @njit(cache=True)
    def step_batch(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec):
        """One control step for every env of the batch (sub-steps, action mapping and clipping,
        reward, time limit, autoreset, observation write, flags). Returns (the number of
        non-finite actions, of envs that (auto)reset, of envs that terminated): with non-finite
        actions (n, 0, 0) before anything is written."""
        n_bad = non_finite(actions)
        if n_bad > 0:
            return n_bad, 0, 0
        X, RB, RR, K0, KF, NC, NZ, KEY, OB = _scratch(int(C[C_NSUB]))
        _mark(C, uniform)
        n_reset, n_terminated = _blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, 0,
                                        n_blocks(W.shape[1]), variant, lean, uniform, wk, X, RB, RR, K0, KF, NC, NZ, KEY,
                                        OB)
        return 0, n_reset, n_terminated

    return step_batch


# ---- the single env's workspace: a batch of one, its observation row (float32) and its block
# scratch in one float64 array F, so that a step of the single env is one compiled call with one
# array argument (numba unboxes each array argument) and no allocation. The outputs and
# then the signals are adjacent: one ``struct`` unpacking reads the reward, the flags and the
# signals an info needs (``batch.SingleBatch.values``).
F_W = 0
F_C = F_W + WIDTH
F_OUT = F_C + C_WIDTH
F_SIG = F_OUT + N_OUT
F_FSIG = F_SIG + N_SIG
F_ACT = F_FSIG + N_SIG
F_OBS = F_ACT + 1  # the observation row: up to K_MAX float32 in K_MAX // 2 float64
F_X = F_OBS + K_MAX // 2
F_RR = F_X + N_X * ROW
F_KEY = F_RR + ROAD_WIDTH * BLOCK
F_OB = F_KEY + BLOCK
F_INT = F_OB + K_MAX * ROW  # K0, KF, NC: 3 BLOCK int64
F_RB = F_INT + 3 * BLOCK  # then RB (RB_ROWS n_sub ROW) and NZ (n_sub NZ_STRIDE)


def single_size(n_sub: int) -> int:
    """Length of the single env's workspace for n_sub sub-steps per control step."""
    return F_RB + RB_ROWS * n_sub * ROW + n_sub * NZ_STRIDE


@njit(cache=True, inline="always")
def _views_of(F, part):
    """The workspace layout: the batch arrays (W, C, actions, sig, out, final_sig, rec) and the
    block scratch (X, RB, RR, K0, KF, NC, NZ, KEY, OB) made of ``part(F, start, shape)``, the
    C-ordered array of the given shape at F[start:]."""
    n_sub = int(F[F_C + C_NSUB])
    ints = part(F, F_INT, (3 * BLOCK,)).view(np.int64)
    nz0 = F_RB + RB_ROWS * n_sub * ROW
    return (part(F, F_W, (WIDTH, 1)), part(F, F_C, (C_WIDTH,)), part(F, F_ACT, (1,)), part(F, F_SIG, (N_SIG, 1)),
            part(F, F_OUT, (N_OUT, 1)), part(F, F_FSIG, (N_SIG, 1)), part(F, F_X, (1, 0, N_SIG)),
            part(F, F_X, (N_X * ROW,)), part(F, F_RB, (RB_ROWS * n_sub * ROW,)), part(F, F_RR, (ROAD_WIDTH * BLOCK,)),
            ints[0:BLOCK], ints[BLOCK:2 * BLOCK], ints[2 * BLOCK:3 * BLOCK], part(F, nz0, (n_sub * NZ_STRIDE,)),
            part(F, F_KEY, (BLOCK,)), part(F, F_OB, (K_MAX * ROW,)))


@njit(cache=True, inline="always")
def _slice(F, start, shape):
    size = 1
    for m in shape:
        size *= m
    return F[start:start + size].reshape(shape)


def _pointer_intrinsic(dtype):
    """An intrinsic that makes a pointer to ``dtype`` from an integer address."""

    @intrinsic
    def as_pointer(typingctx, address):
        sig = types.CPointer(dtype)(types.uintp)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return as_pointer


#: a float64 pointer from an integer address; a float32 pointer from one
_as_pointer = _pointer_intrinsic(types.float64)
_as_f32_pointer = _pointer_intrinsic(types.float32)


@njit(cache=True, inline="always")
def _obs_row(F, n_obs):
    """The single env's observation row in workspace F (F_OBS: n_obs float32, shape (1, n_obs)),
    without a reference count (``_unowned``)."""
    return carray(_as_f32_pointer(uintp(F.ctypes.data) + uintp(8 * F_OBS)), (1, n_obs))


def single_obs(F: np.ndarray, n_obs: int) -> np.ndarray:
    """The observation row of workspace F as a numpy view, (1, n_obs) float32."""
    return F[F_OBS:F_OBS + K_MAX // 2].view(np.float32)[:n_obs].reshape(1, n_obs)


@njit(cache=True, inline="always")
def _unowned(F, start, shape):
    """``_slice(F, start, shape)`` (F contiguous) as an array without a reference count: numba
    counts the references of every view and of every array argument of an inlined function with
    atomic operations, a large part of a one-env step (docs/performance.md); and without numba's
    reshape, a helper call. Valid while F is, so only inside
    the call that receives F: never returned or stored."""
    return carray(_as_pointer(uintp(F.ctypes.data) + uintp(8 * start)), shape)


@njit(cache=True, inline="always")
def _flat(A):
    """A C-contiguous 2-D float64 array as a 1-D array, like ``A.reshape(A.size)`` but without
    the reshape helper's call and the view's reference count (``_unowned``); ValueError for an
    array that is not C-contiguous. Valid only inside the call that receives A."""
    rows, cols = A.shape
    if (cols > 1 and A.strides[1] != 8) or (rows > 1 and A.strides[0] != 8 * cols):
        raise ValueError("the kernel's batch arrays must be C-contiguous")
    return carray(_as_pointer(uintp(A.ctypes.data)), A.size)


@njit(cache=True, inline="always")
def single_views(F):
    """The batch arrays and the block scratch of workspace F as views (``_views_of``;
    ``batch.SingleBatch`` takes the first six from Python: the one definition of the layout, with
    ``F_OBS`` for the observation row, ``_obs_row`` and ``single_obs``)."""
    return _views_of(F, _slice)


def _make_single(variant: int, lean: bool, uniform: bool, wk: bool = False):
    """The single env's compiled step for one damper specialisation, full or lean, with per-env
    or uniform parameters (see ``_make_stepper``)."""

    # the signature admits contiguous arrays only: the views are made from F's address
    @njit("void(float64[::1], float64)", cache=True, error_model="numpy")
    def step_single(F, a):
        """One control step of the single env held in workspace F (``single_size``) with action a:
        the batch kernel's blocks for a batch of one, on views of the workspace without reference
        counts (``_unowned``), the observation row included (``_obs_row``)."""
        n_sub = int(F[F_C + C_NSUB]) if F.shape[0] > F_RB else -1
        n_obs = int(F[F_C + C_NOBS]) if n_sub > 0 else 0
        if n_sub < 1 or F.shape[0] != F_RB + RB_ROWS * n_sub * ROW + n_sub * NZ_STRIDE or not 0 < n_obs <= K_MAX:
            raise ValueError("not a single env's workspace (kernel.single_size)")
        obs = _obs_row(F, n_obs)
        W, C, actions, sig, out, final_sig, rec, X, RB, RR, K0, KF, NC, NZ, KEY, OB = _views_of(F, _unowned)
        actions[0] = a
        _mark(C, uniform)
        # ``_blocks`` for the one block of a batch of one, written out. numba compiles a call with
        # literal arguments for their values: begin and end get (b0, nb) = (0, 1) as constants
        # and fold their loops over envs (two more compilations, shared by all variants), while
        # the integrator gets run-time values (nb = obs.shape[0] = 1, j0 = nb - 1
        # = 0), so that it is the batch's own compiled loop and not one more for every variant
        _begin_block(W, C, actions, 0, 1, X, RB, RR, K0, KF, NC, NZ, KEY, OB)
        nb = obs.shape[0]
        _integrate_variant(X, RB, nb, nb - 1, n_sub, n_sub, C[C_H], variant, lean, uniform, wk, _wk_coefficients(C))
        _end_block(W, C, X, 0, 1, obs, sig, out, obs, final_sig, OB)

    return step_single


_STEPPERS: dict[tuple[str, int, bool, bool, bool], object] = {}


def _compiled_step(kind: str, variant: int, lean: bool, uniform: bool, wk: bool = False):
    """The compiled step of ``kind`` ("serial", "parallel" or "single") for a damper
    specialisation, full or lean, with per-env or uniform parameters, made on first use (and
    cached on disk by numba)."""
    key = (kind, int(variant), bool(lean), bool(uniform), bool(wk))
    f = _STEPPERS.get(key)
    if f is None:
        if key[1] not in VARIANTS:
            raise ValueError(f"unknown damper specialisation {variant!r}; valid: {sorted(VARIANTS)}")
        f = _STEPPERS[key] = (_make_single(key[1], key[2], key[3], key[4]) if kind == "single"
                              else _make_stepper(key[1], kind == "parallel", key[2], key[3], key[4]))
    return f


def single_stepper(variant: int, lean: bool = False, uniform: bool = False, wk: bool = False):
    """The single env's step for a damper specialisation: ``f(F, a)`` (``_make_single``)."""
    return _compiled_step("single", variant, lean, uniform, wk)


def single_entry(variant: int, lean: bool = False, uniform: bool = False, wk: bool = False):
    """``single_stepper(variant, lean, uniform)``'s compiled entry point: the same function, called
    without the dispatcher's matching of argument types (~0.2 us of a step). It checks only the
    array's item size, so it is for ``batch.SingleBatch``'s own workspace; the dispatcher itself
    where numba does not expose the entry point."""
    f = single_stepper(variant, lean, uniform, wk)
    try:
        return f.overloads[f.signatures[0]].entry_point
    except (AttributeError, IndexError, KeyError):
        return f


def stepper(variant: int, parallel: bool = False, lean: bool = False, uniform: bool = False, wk: bool = False):
    """The step kernel for a damper specialisation (``dampers.core.variant``), full or lean
    (``batch.lean``), with per-env or ``uniform`` plant and damper parameters (``batch.uniform``:
    the same in every env and episode), compiled on first use and cached on disk:
    ``f(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec) -> (n_non_finite, n_reset,
    n_terminated)`` (``_make_stepper``)."""
    return _compiled_step("parallel" if parallel else "serial", variant, lean, uniform, wk)


@njit(cache=True)
def reset_rows(W, C, idx, obs, sig):
    """Start new episodes in rows ``idx`` from their current spec and write their observations."""
    for m in range(idx.shape[0]):
        i = idx[m]
        init_row(W[:, i], C, sig[:, i])
        write_obs(W[:, i], C, sig[:, i], obs[i])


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
