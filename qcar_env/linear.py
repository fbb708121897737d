"""Linearisation of the kernel's right-hand side (no second copy of the equations).

``linearize`` differentiates :func:`qcar_env.kernel.rhs_at` at static equilibrium by central
differences, which is exact up to round-off for the passive eq. (1)-(2), so the state-space
model used for modal analysis, transmissibility and LQR design is the simulated model itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel as K
from .batch import damper_row, plant_row
from .config import EnvConfig
from .dampers import make_damper
from .params import VehicleParams


@dataclass(frozen=True)
class StateSpace:
    """x' = A x + B_u U_c + B_r [r, r']; x = [z_s, z_u, ż_s, ż_u]; U_c is the actuator force of
    eq. (2) (+ on the body, - on the wheel)."""

    a: np.ndarray
    b_u: np.ndarray
    b_r: np.ndarray


def _plant(vehicle: VehicleParams, cfg: EnvConfig | None, damper: bool):
    if cfg is None:
        cfg = EnvConfig(vehicle=vehicle, damper=make_damper("passive"))
    return plant_row(vehicle, cfg), damper_row(cfg.damper if damper else make_damper("passive"))


def _rhs(P: np.ndarray, D: np.ndarray, n: int, voltage: float = 0.0):
    def f(x: np.ndarray, fa: float = 0.0, r: float = 0.0, dr: float = 0.0) -> np.ndarray:
        xx = np.zeros(6)
        xx[:n] = x
        dx, _ = K.rhs_at(P, D, xx, float(voltage), r, dr, fa)
        return dx[:n]

    return f


def _columns(f, n: int, eps: float) -> np.ndarray:
    """Central-difference Jacobian of f: R^n -> R^n at 0."""
    a = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        a[:, j] = (f(e) - f(-e)) / (2 * eps)
    return a


def linearize(vehicle: VehicleParams, cfg: EnvConfig | None = None, eps: float = 1e-6) -> StateSpace:
    """The quarter car linearised about rest, with the MR force left out as the actuator input
    U_c (eq. (2)); ``cfg`` (default: the passive suspension) sets the parallel damping c_s of
    the plant as fitted (``VehicleParams.c_s_semi_active`` when it carries an MR damper)."""
    f = _rhs(*_plant(vehicle, cfg, damper=False), 4)
    x0 = np.zeros(4)
    b_u = ((f(x0, fa=eps) - f(x0, fa=-eps)) / (2 * eps)).reshape(4, 1)
    b_r = np.column_stack([(f(x0, r=eps) - f(x0, r=-eps)) / (2 * eps), (f(x0, dr=eps) - f(x0, dr=-eps)) / (2 * eps)])
    return StateSpace(_columns(f, 4, eps), b_u, b_r)


def jacobian(cfg: EnvConfig, voltage: float = 0.0, eps: float = 1e-7) -> np.ndarray:
    """Jacobian about rest of the full plant of ``cfg`` (its damper included, at a constant
    voltage) on [z_s, z_u, ż_s, ż_u, damper states]: small-amplitude dynamics with the damper
    in its linear regime."""
    n = 4 + cfg.damper.n_states
    return _columns(_rhs(*_plant(cfg.vehicle, cfg, damper=True), n, voltage), n, eps)


def modes(vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(natural frequencies [Hz], damping ratios) of the passive quarter car, body mode first."""
    lam = np.linalg.eigvals(linearize(vehicle).a)
    lam = lam[np.imag(lam) > 0]
    lam = lam[np.argsort(np.abs(lam))]
    wn = np.abs(lam)
    return wn / (2 * np.pi), -np.real(lam) / wn


def transmissibility(vehicle: VehicleParams, f: np.ndarray) -> np.ndarray:
    """Complex body-displacement response z_s/r of the passive model at frequencies f [Hz]."""
    ss = linearize(vehicle)
    out = np.empty(len(np.atleast_1d(f)), dtype=complex)
    for i, fi in enumerate(np.atleast_1d(f)):
        s = 2j * np.pi * fi
        x = np.linalg.solve(s * np.eye(4) - ss.a, ss.b_r @ np.array([1.0, s]))
        out[i] = x[0]
    return out
