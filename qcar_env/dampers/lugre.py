"""LuGre friction model of an MR damper: paper eqs. (6)-(8), Table 4.

    F_mr = σ_0(u) y + σ_1 ẏ + σ_2(u) ż                                     (6)
    ẏ    = ż - |ż| y / y_ss(ż)                                             (7)
    y_ss = (F_c + (F_s - F_c) exp(-(ż/v_s)^2)) / σ_0                       (8)

The paper gives the model at 5 V only. The voltage law is that of the LuGre MR-damper model
of Jiménez & Álvarez-Icaza (2005, "LuGre friction model for a magnetorheological damper",
Struct. Control Health Monit. 12:91-116): F = σ_a y + σ_0b y u + σ_1 ẏ + σ_2a ż + σ_2b ż u,
i.e. the force-side stiffness σ_0(u) = σ_a + σ_0b u and viscous term σ_2(u) = σ_2a + σ_2b u are
affine in u, while the bristle dynamics (7)-(8) keep the table's σ_0 = 500 N/m. As for the
Bingham model the field-off parts are 20 % of the 5 V values, so σ_0(5 V) = 500 N/m and
σ_2(5 V) = 0.6 N s/m exactly as in Table 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class LuGreParams(Packed):
    """Table 4 at 5 V, with the voltage law above.

    Attributes:
        f_c: Coulomb friction force [N].
        f_s: stiction force [N].
        v_s: Stribeck velocity [m/s].
        sigma0: bristle stiffness in the dynamics (8) [N/m].
        sigma_a: force-side bristle stiffness at 0 V [N/m].
        sigma_b: its gain [N/m/V].
        sigma1: bristle damping [N s/m].
        sigma2_a: viscous friction at 0 V [N s/m].
        sigma2_b: its gain [N s/m/V].
    """

    f_c: float = 10.0
    f_s: float = 25.0
    v_s: float = 0.04
    sigma0: float = 500.0
    sigma_a: float = 100.0
    sigma_b: float = 80.0
    sigma1: float = 1.0e4
    sigma2_a: float = 0.12
    sigma2_b: float = 0.096

    name: ClassVar[str] = "lugre"
    n_states: ClassVar[int] = 1
    v_max: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        if not (self.f_c > 0 and self.f_s > 0 and self.v_s > 0 and self.sigma0 > 0):
            raise ValueError("LuGreParams.f_c, f_s, v_s and sigma0 must be > 0")



_I = slots(LuGreParams)
_F_C, _F_S, _V_S, _SIGMA0 = _I["f_c"], _I["f_s"], _I["v_s"], _I["sigma0"]
_SIGMA_A, _SIGMA_B, _SIGMA1, _SIGMA2_A, _SIGMA2_B = (_I["sigma_a"], _I["sigma_b"], _I["sigma1"], _I["sigma2_a"],
                                                     _I["sigma2_b"])


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eqs. (6)-(8): (F_mr, dy/dt, 0) with s0 = y, the mean bristle deflection [m]."""
    r = v / p[_V_S]
    y_ss = (p[_F_C] + (p[_F_S] - p[_F_C]) * math.exp(-r * r)) / p[_SIGMA0]
    dy = v - abs(v) * s0 / y_ss
    force = (p[_SIGMA_A] + p[_SIGMA_B] * u) * s0 + p[_SIGMA1] * dy + (p[_SIGMA2_A] + p[_SIGMA2_B] * u) * v
    return force, dy, 0.0


MODEL = DamperModel(LuGreParams, rhs, "eqs. (6)-(8), Table 4")
