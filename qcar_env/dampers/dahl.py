"""Dahl model of an MR damper: paper eqs. (4)-(5), Table 3.

    F_mr = k ż + (k_wa + k_wb v) w                                        (4)
    ẇ    = ρ (ż - |ż| w)                                                   (5)

w is the dimensionless hysteresis state (|w| -> 1 over a stroke of about 1/ρ); the voltage
law k_wa + k_wb v is the paper's own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class DahlParams(Packed):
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



_I = slots(DahlParams)
_K, _K_WA, _K_WB, _RHO = _I["k"], _I["k_wa"], _I["k_wb"], _I["rho"]


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eqs. (4)-(5): (F_mr, dw/dt, 0) with s0 = w."""
    force = p[_K] * v + (p[_K_WA] + p[_K_WB] * u) * s0
    return force, p[_RHO] * (v - abs(v) * s0), 0.0


MODEL = DamperModel(DahlParams, rhs, "eqs. (4)-(5), Table 3")
