"""Compiled dispatch over the damper models, derived from ``registry.MODELS``, and the
damper-only integrator behind :func:`qcar_env.dampers.response`.

Each model's equations live in its own module; this file only selects one by its code. The
dispatch is a chain of ``numba.extending.overload`` s resolved while numba types a call: with a
compile-time model (a kernel variant) only that model's code is compiled, with a run-time code
(``damper_rhs``) one branch per registered model. An unknown code gives a NaN force (the Python
side refuses one first: ``registry.variant`` for a batch's config, ``Batch.set_spec`` for every
spec row).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.tuple import tuple_setitem
from numba.extending import overload

from .._overload import literal
from .registry import MODELS, VARIANTS, specialisation, variant

__all__ = ["GENERIC", "VARIANTS", "damper_rhs", "rhs_of", "response_kernel", "specialised", "stage_of", "stage_s1",
           "variant"]

#: the variant of a row whose model is known at run time only (dispatch on its code, p[0])
GENERIC = -1


def rhs_of(variant, p, x, v, u, s0, s1):
    """(F_mr, ds0/dt, ds1/dt) of kernel variant ``variant`` (a compile-time constant; GENERIC:
    the model coded in p[0]) at input displacement x [m], velocity v [m/s], applied voltage u [V]
    and internal states s0, s1. Compiled code only (an overload)."""
    raise NotImplementedError("rhs_of is compiled code: call it from a numba function")


def _rhs_from(code, start, p, x, v, u, s0, s1):
    raise NotImplementedError


def _stage_from(code, start, p, s1_start, ds):
    raise NotImplementedError


def stage_of(variant, p, s1_start, dx, ds0):
    """``stage_s1`` of kernel variant ``variant`` (a compile-time constant; GENERIC: the model
    coded in p[0]). Compiled code only (an overload)."""
    raise NotImplementedError("stage_of is compiled code: call it from a numba function")


@overload(rhs_of, inline="always", prefer_literal=True)
def _rhs_of(variant, p, x, v, u, s0, s1):
    var = literal(variant, "rhs_of's variant")
    if var == GENERIC:
        return lambda variant, p, x, v, u, s0, s1: _rhs_from(int(p[0]), 0, p, x, v, u, s0, s1)
    f = MODELS[specialisation(var)[0]].rhs
    return lambda variant, p, x, v, u, s0, s1: f(p, x, v, u, s0, s1)


@overload(_rhs_from, prefer_literal=True)
def _rhs_chain(code, start, p, x, v, u, s0, s1):
    i = literal(start, "the chain's start")
    if i == len(MODELS):
        return lambda code, start, p, x, v, u, s0, s1: (np.nan, 0.0, 0.0)
    f = MODELS[i].rhs
    nxt = i + 1

    def impl(code, start, p, x, v, u, s0, s1):
        if code == i:
            return f(p, x, v, u, s0, s1)
        return _rhs_from(code, nxt, p, x, v, u, s0, s1)

    return impl


# (the chains and stage_of are not inlined by numba: nested inlining trips its IR checks on a
# model's branches and grows LLVM's block names past their limit; LLVM inlines them)
@overload(stage_of, prefer_literal=True)
def _stage_of(variant, p, s1_start, dx, ds0):
    var = literal(variant, "stage_of's variant")
    if var == GENERIC:
        return lambda variant, p, s1_start, dx, ds0: stage_s1(p, s1_start, dx, ds0)
    g = MODELS[specialisation(var)[0]].stage_map
    if g is None:
        return lambda variant, p, s1_start, dx, ds0: s1_start
    return lambda variant, p, s1_start, dx, ds0: g(p, s1_start, dx - ds0)


@overload(_stage_from, prefer_literal=True)
def _stage_chain(code, start, p, s1_start, ds):
    i = literal(start, "the chain's start")
    while i < len(MODELS) and MODELS[i].stage_map is None:
        i += 1
    if i == len(MODELS):
        return lambda code, start, p, s1_start, ds: s1_start
    g = MODELS[i].stage_map
    nxt = i + 1

    def impl(code, start, p, s1_start, ds):
        if code == i:
            return g(p, s1_start, ds)
        return _stage_from(code, nxt, p, s1_start, ds)

    return impl


def specialised(variant, p):
    """The packed damper row ``p`` (a tuple) with the values that ``variant`` (a compile-time
    constant) fixes written as constants: the model code (so that the dispatch on p[0] compiles
    away) and a specialisation's parameter (``registry.specialisation``); GENERIC leaves p as it
    is. A batch's loop over envs then holds one model's arithmetic only. Compiled code only."""
    raise NotImplementedError("specialised is compiled code: call it from a numba function")


@overload(specialised, inline="always", prefer_literal=True)
def _specialised(variant, p):
    var = literal(variant, "specialised's variant")
    if var == GENERIC:
        return lambda variant, p: p
    code, fixed = specialisation(var)
    fc = float(code)
    if not fixed:
        return lambda variant, p: tuple_setitem(p, 0, fc)
    ((idx, val),) = fixed.items()
    return lambda variant, p: tuple_setitem(tuple_setitem(p, 0, fc), idx, val)


@njit(cache=True, inline="always")
def damper_rhs(p, x, v, u, s0, s1):
    """(F_mr, ds0/dt, ds1/dt) of the model coded in p[0], at input displacement x [m],
    velocity v [m/s], applied voltage u [V] and internal states s0, s1."""
    return _rhs_from(int(p[0]), 0, p, x, v, u, s0, s1)


@njit(cache=True, inline="always")
def stage_s1(p, s1_start, dx, ds0):
    """Value of the second internal state at an RK4 stage.

    For models integrated by RK4 this is the stage value itself (the caller passes it through
    unchanged); for a model with a ``stage_map`` (Spencer's stiff z) it is the exact map of the
    relative path dx - ds0 since the start of the sub-step.
    """
    return _stage_from(int(p[0]), 0, p, s1_start, dx - ds0)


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
