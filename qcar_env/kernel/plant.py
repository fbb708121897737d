"""The quarter car: paper eqs. (1)-(2) for one env, with the damper models of ``dampers`` and
the core options (sprung wiring, end stops, tyre lift-off), its stored energy and its signals."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uintp

from .._fma import fma
from ..dampers.core import GENERIC, rhs_of
from ..roads.core import filter_gains, filter_input, road_eval
from .layout import *  # noqa: F403  (the row constants)
from .wk import wk_signals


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
    # (stored_energy) is dissipated: c_u (r' - z_u')^2 in contact
    pv = P[P_CS] * v * v + (ft - fk) * vt
    return -fs * P[P_IMS], (fs + ft) * P[P_IMU], ds0, ds1, F, ft, ft * dr, pv, F * v


@njit(cache=True, error_model="numpy")
def plant_rhs_stage(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa, full):
    """``plant_rhs_of`` as a function of its own, for the integrator's four RK4 stages. Its
    arguments there are scalars and tuples (no reference counts), so LLVM inlines it into the SIMD
    loop all the same, while numba infers its types once instead of at four call sites of every
    integrator (docs/performance.md)."""
    return plant_rhs_of(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa, full)


@njit(cache=True, inline="always")
def plant_rhs(P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa):
    """``plant_rhs_of`` for any damper model (dispatch on D[0])."""
    return plant_rhs_of(GENERIC, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, fa)


@njit(cache=True, inline="always")
def damper_x(P, zs, zu, full=True):
    if full and P[P_WIRING] == WIRING_SPRUNG:
        return zs
    return zs - zu


@njit(cache=True, inline="always")
def stored_energy(P, zs, zu, dzs, dzu, r):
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
def signals_at(variant, P, D, zs, zu, dzs, dzu, s0, s1, u, r, dr, t, er, ev, em, v_cmd, out, base, stride):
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
    out[uintp(base + G_ESTORED * stride)] = stored_energy(P, zs, zu, dzs, dzu, r)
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


@njit(cache=True)
def signals(Wi, h, v_cmd, sig):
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
    a_s = signals_at(GENERIC, P, D, Wi[S_ZS], Wi[S_ZU], Wi[S_DZS], Wi[S_DZU], Wi[S_D0], Wi[S_D1], Wi[S_U], r,
                      dr, t, Wi[S_EROAD], Wi[S_EVISC], Wi[S_EMR], v_cmd, sig, 0, 1)
    wk_signals(Wi[S_AW], Wi[S_AW2], Wi[S_FT2], k + 1.0, sig, 0, 1)
    return a_s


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
