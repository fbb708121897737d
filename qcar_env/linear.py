"""Linearisation of the kernel's right-hand side (no second copy of the equations).

``linearize`` differentiates :func:`qcar_env.kernel.rhs_at` at static equilibrium by central
differences, which is exact up to round-off for the passive eq. (1)-(2), so the state-space
model used for modal analysis, transmissibility and LQR design is the simulated model itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel as K
from .params import VehicleParams


@dataclass(frozen=True)
class StateSpace:
    """x' = A x + B_u U_c + B_r [r, r']; x = [z_s, z_u, ż_s, ż_u]; U_c is the actuator force of
    eq. (2) (+ on the body, - on the wheel)."""

    a: np.ndarray
    b_u: np.ndarray
    b_r: np.ndarray


def linearize(vehicle: VehicleParams, cfg: "EnvConfig | None" = None, eps: float = 1e-6) -> StateSpace:
    """The quarter car linearised about rest, with the MR force left out as the actuator input
    U_c (eq. (2)); ``cfg`` (default: the passive suspension) sets the parallel damping c_s of
    the plant as fitted (``VehicleParams.c_s_semi_active`` when it carries an MR damper)."""
    from .batch import damper_row, plant_row
    from .config import EnvConfig
    from .dampers import make_damper

    if cfg is None:
        cfg = EnvConfig(vehicle=vehicle, damper=make_damper("passive"))
    P = plant_row(vehicle, cfg)
    D = damper_row(make_damper("passive"))

    def f(x: np.ndarray, fa: float = 0.0, r: float = 0.0, dr: float = 0.0) -> np.ndarray:
        xx = np.zeros(6)
        xx[:4] = x
        dx, _ = K.rhs_at(P, D, xx, 0.0, r, dr, fa)
        return dx[:4]

    x0 = np.zeros(4)
    a = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        a[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * eps)
    b_u = ((f(x0, fa=eps) - f(x0, fa=-eps)) / (2 * eps)).reshape(4, 1)
    b_r = np.column_stack([(f(x0, r=eps) - f(x0, r=-eps)) / (2 * eps), (f(x0, dr=eps) - f(x0, dr=-eps)) / (2 * eps)])
    return StateSpace(a, b_u, b_r)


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
