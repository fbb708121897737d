"""Bingham plastic model of an MR damper: paper eq. (3), Table 2.

    F_mr = F_c(u) sgn(ż) + c_0 ż + F_0                                    (3)

The sign function is smoothed as tanh(ż / v_eps), which adds a viscous slope F_c / v_eps
around zero velocity. The paper gives F_c = 100 N at its 5 V only; the voltage law is the
affine yield-force law of the controllable Bingham model (Stanway, Sproston & Stevens 1987,
J. Electrostatics 20:167-184; Spencer et al. 1997, J. Eng. Mech. 123(3):230-238, eq. (1)):

    F_c(u) = F_ca + F_cb u

with the field-off part taken as 20 % of the 5 V value (F_ca = 20 N, F_cb = 16 N/V), so
F_c(5 V) = 100 N exactly as in Table 2. c_0 and F_0 do not depend on u.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class BinghamParams(Packed):
    """Table 2 at 5 V, with the voltage law above.

    Attributes:
        c0: damping coefficient [N s/m].
        f0: offset force [N].
        fc_a: yield (Coulomb) force at 0 V [N].
        fc_b: yield-force gain [N/V].
        v_eps: velocity scale of the tanh smoothing of sgn [m/s].
    """

    c0: float = 320.0
    f0: float = 10.0
    fc_a: float = 20.0
    fc_b: float = 16.0
    v_eps: float = 0.01

    name: ClassVar[str] = "bingham"
    n_states: ClassVar[int] = 0
    v_max: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        if not self.v_eps > 0:
            raise ValueError(f"BinghamParams.v_eps must be > 0, got {self.v_eps!r}")



_I = slots(BinghamParams)
_C0, _F0, _FC_A, _FC_B, _V_EPS = _I["c0"], _I["f0"], _I["fc_a"], _I["fc_b"], _I["v_eps"]


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eq. (3): (F_mr, 0, 0); x, v are the damper's input displacement and velocity."""
    fc = p[_FC_A] + p[_FC_B] * u
    return fc * math.tanh(v / p[_V_EPS]) + p[_C0] * v + p[_F0], 0.0, 0.0


MODEL = DamperModel(BinghamParams, rhs, "eq. (3), Table 2")
