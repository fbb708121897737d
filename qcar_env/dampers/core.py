"""Compiled dispatch over the damper models (one branch per model) and the damper-only
integrator behind :func:`qcar_env.dampers.response`.

Each model's equations live in its own module; this file only selects one by its code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import bingham, bouc_wen, dahl, lugre, passive, spencer, variable

#: kernel specialisation of Bouc-Wen with n = 2 (|y|^(n-1) = |y|: no power function in the loop)
BOUC_WEN_N2 = 100 + bouc_wen.CODE
#: the step kernel's specialisations: one per model code, and BOUC_WEN_N2
VARIANTS = (passive.CODE, bingham.CODE, dahl.CODE, lugre.CODE, bouc_wen.CODE, spencer.CODE, variable.CODE,
            BOUC_WEN_N2)


def variant(row: np.ndarray, randomized: tuple[str, ...] = ()) -> int:
    """The kernel specialisation for a batch whose damper rows are ``row`` (packed), with the
    parameters named in ``randomized`` varying per episode."""
    code = int(row[0])
    if code == bouc_wen.CODE and row[4] == 2.0 and "n" not in randomized:
        return BOUC_WEN_N2
    return code


@njit(cache=True, inline="always")
def specialised(variant, p):
    """The packed damper row ``p`` (a tuple) with the values that ``variant`` fixes written as
    constants: the model code (so the dispatch below compiles away) and, for BOUC_WEN_N2, the
    exponent. A batch's loop over envs then holds one model's arithmetic only."""
    if variant == BOUC_WEN_N2:
        return (float(bouc_wen.CODE), p[1], p[2], p[3], 2.0, p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12],
                p[13])
    return (float(variant), p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13])


@njit(cache=True, inline="always")
def damper_rhs(p, x, v, u, s0, s1):
    """(F_mr, ds0/dt, ds1/dt) of the model coded in p[0], at input displacement x [m],
    velocity v [m/s], applied voltage u [V] and internal states s0, s1."""
    code = int(p[0])
    if code == bingham.CODE:
        return bingham.rhs(p, x, v, u, s0, s1)
    elif code == dahl.CODE:
        return dahl.rhs(p, x, v, u, s0, s1)
    elif code == lugre.CODE:
        return lugre.rhs(p, x, v, u, s0, s1)
    elif code == bouc_wen.CODE:
        return bouc_wen.rhs(p, x, v, u, s0, s1)
    elif code == spencer.CODE:
        return spencer.rhs(p, x, v, u, s0, s1)
    elif code == variable.CODE:
        return variable.rhs(p, x, v, u, s0, s1)
    return passive.rhs(p, x, v, u, s0, s1)


@njit(cache=True, inline="always")
def stage_s1(p, s1_start, dx, ds0):
    """Value of the second internal state at an RK4 stage.

    For models integrated by RK4 this is the stage value itself (the caller passes it through
    unchanged); for Spencer's stiff z it is the exact map of the relative path dx - ds0 since
    the start of the sub-step.
    """
    if int(p[0]) == spencer.CODE:
        return spencer.z_map(p, s1_start, dx - ds0)
    return s1_start


@njit(cache=True)
def response_kernel(p, x, u, dt, n_sub):
    """Drive the damper with a piecewise-linear displacement x[k] (sampled at dt) and voltage
    u[k] held over each interval; RK4 with n_sub sub-steps per interval.

    Returns (force[k], states[k, 2]); the force at sample k uses the central-difference velocity.
    """
    n = x.shape[0]
    force = np.empty(n)
    states = np.zeros((n, 2))
    s0 = 0.0
    s1 = 0.0
    h = dt / n_sub
    for k in range(n):
        if n == 1:
            vk = 0.0
        elif k == 0:
            vk = (x[1] - x[0]) / dt
        elif k == n - 1:
            vk = (x[n - 1] - x[n - 2]) / dt
        else:
            vk = (x[k + 1] - x[k - 1]) / (2.0 * dt)
        f, _, _ = damper_rhs(p, x[k], vk, u[k], s0, s1)
        force[k] = f
        states[k, 0] = s0
        states[k, 1] = s1
        if k == n - 1:
            break
        v = (x[k + 1] - x[k]) / dt
        uk = u[k]
        for j in range(n_sub):
            xa = x[k] + v * h * j
            _, a0, a1 = damper_rhs(p, xa, v, uk, s0, s1)
            t1 = stage_s1(p, s1 + 0.5 * h * a1, 0.5 * h * v, 0.5 * h * a0)
            _, b0, b1 = damper_rhs(p, xa + 0.5 * h * v, v, uk, s0 + 0.5 * h * a0, t1)
            t2 = stage_s1(p, s1 + 0.5 * h * b1, 0.5 * h * v, 0.5 * h * b0)
            _, c0, c1 = damper_rhs(p, xa + 0.5 * h * v, v, uk, s0 + 0.5 * h * b0, t2)
            t3 = stage_s1(p, s1 + h * c1, h * v, h * c0)
            _, d0, d1 = damper_rhs(p, xa + h * v, v, uk, s0 + h * c0, t3)
            ds0 = h * (a0 + 2.0 * b0 + 2.0 * c0 + d0) / 6.0
            s1 = stage_s1(p, s1 + h * (a1 + 2.0 * b1 + 2.0 * c1 + d1) / 6.0, h * v, ds0)
            s0 = s0 + ds0
    return force, states
