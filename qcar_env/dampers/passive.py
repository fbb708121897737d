"""No MR damper: the passive suspension of the paper's eq. (1).

The suspension is then the spring k_s and damper c_s of the vehicle alone (U_c = 0 in eq. (2)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed


@dataclass(frozen=True)
class PassiveParams(Packed):
    """No parameters: the MR damper is absent."""

    name: ClassVar[str] = "passive"
    n_states: ClassVar[int] = 0
    v_max: ClassVar[float] = 5.0


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """(force, ds0/dt, ds1/dt) = (0, 0, 0)."""
    return 0.0, 0.0, 0.0


MODEL = DamperModel(PassiveParams, rhs, "eq. (1): no MR damper (U_c = 0 in eq. (2))")
