"""Dahl model of an MR damper: paper eqs. (4)-(5), Table 3.

    F_mr = k ż + (k_wa + k_wb v) w                                        (4)
    ẇ    = ρ (ż - |ż| w)                                                   (5)

w is the dimensionless hysteresis state (|w| -> 1 over a stroke of about 1/ρ); the voltage
law k_wa + k_wb v is the paper's own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

CODE = 2


@dataclass(frozen=True)
class DahlParams:
    """Table 3: k, k_wa, k_wb, ρ = 350, 800, 250, 25 (used at v = 5 V in the paper).

    Attributes:
        k: viscous coefficient [N s/m].
        k_wa: hysteretic force at 0 V [N].
        k_wb: hysteretic force gain [N/V].
        rho: hysteresis shape parameter [1/m].
    """

    k: float = 350.0
    k_wa: float = 800.0
    k_wb: float = 250.0
    rho: float = 25.0

    name: ClassVar[str] = "dahl"
    n_states: ClassVar[int] = 1
    v_max: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        if not self.rho > 0:
            raise ValueError(f"DahlParams.rho must be > 0, got {self.rho!r}")

    def pack(self) -> np.ndarray:
        return np.array([CODE, self.k, self.k_wa, self.k_wb, self.rho], dtype=np.float64)


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eqs. (4)-(5): (F_mr, dw/dt, 0) with s0 = w."""
    force = p[1] * v + (p[2] + p[3] * u) * s0
    return force, p[4] * (v - abs(v) * s0), 0.0
