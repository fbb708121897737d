"""The ideal semi-active damper of the control literature: a viscous damper whose coefficient
follows the command, with no hysteresis and no internal state.

    F = c(u) ż,   c(u) = c_min + (c_max - c_min) u / u_max

ż is the damper's input velocity (ż_s - ż_u with the relative wiring) and u the applied command
[V] after the current driver (``voltage_lag``), so that u = u_max gives c_max. This is the
damper that the semi-active control laws are designed for (Karnopp, Crosby & Harwood 1974;
Savaresi et al. 2010, "Semi-Active Suspension Control Design for Vehicles", ch. 3): it bounds
what any real (MR) damper of the same range can do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class VariableParams(Packed):
    """Damping range of the ideal variable damper.

    Attributes:
        c_min: damping coefficient at u = 0 [N s/m].
        c_max: damping coefficient at u = u_max [N s/m].
    """

    c_min: float = 300.0
    c_max: float = 4000.0

    name: ClassVar[str] = "variable"
    n_states: ClassVar[int] = 0
    #: the rated command u_max [V] that gives c_max
    v_max: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        for name in ("c_min", "c_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"VariableParams.{name} must be a finite number >= 0, got {v!r}")
        if not self.c_max >= self.c_min:
            raise ValueError(f"VariableParams.c_max must be >= c_min, got c_min={self.c_min!r}, c_max={self.c_max!r}")

    def damping(self, u: float) -> float:
        """c(u) [N s/m] at command u [V]."""
        return self.c_min + (self.c_max - self.c_min) * u / self.v_max

    @property
    def slope(self) -> float:
        """dc/du [N s/m/V]."""
        return (self.c_max - self.c_min) / self.v_max


#: the packed row: c(u) = c_min + slope u
ROW = ("c_min", "slope")
_I = slots(VariableParams, ROW)
_C_MIN, _SLOPE = _I["c_min"], _I["slope"]


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """(F, 0, 0) with F = c(u) v; x is unused (no spring, no state)."""
    return (p[_C_MIN] + p[_SLOPE] * u) * v, 0.0, 0.0


MODEL = DamperModel(VariableParams, rhs, "F = c(u) ż (Karnopp et al. 1974; Savaresi et al. 2010, ch. 3)", row=ROW)
