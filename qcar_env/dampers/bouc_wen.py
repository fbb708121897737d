"""Bouc-Wen model of an MR damper: paper eqs. (9)-(11), Table 5.

    ẏ    = -γ |ż| y |y|^(n-1) - β ż |y|^n + A ż                            (9)
    F_mr = C_0(u) ż + K_0 z + α(u) y + f_0                                  (10)
    C_0(u) = C_0a + C_0b u,   α(u) = α_0a + α_0b u                          (11)

Eq. (9) is printed with β z |y|^n (displacement); that is a typo for the standard Bouc-Wen
term β ż |y|^n (velocity), which is what this module implements. With the paper's β = 0 the two
coincide. y has the units of z (m) since A is dimensionless; it saturates at (A/(γ+β))^(1/n).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .._fma import fma
from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class BoucWenParams(Packed):
    """Table 5: γ, β, A, n = 1, 0, 1.5, 2; K_0 = 300 N/m; C_0a, C_0b, α_0a, α_0b = 4400, 442,
    10872, 49616; f_0 = 0 (used at u = 5 V in the paper).

    Attributes:
        gamma: [1/m^n]. beta: [1/m^n]. a: dimensionless. n: exponent (>= 1).
        k0: spring element [N/m]. c0a [N s/m], c0b [N s/m/V]. alpha_a [N/m], alpha_b [N/m/V].
        f0: pre-yield (offset) force [N].
    """

    gamma: float = 1.0
    beta: float = 0.0
    a: float = 1.5
    n: float = 2.0
    k0: float = 300.0
    c0a: float = 4400.0
    c0b: float = 442.0
    alpha_a: float = 10872.0
    alpha_b: float = 49616.0
    f0: float = 0.0

    name: ClassVar[str] = "bouc_wen"
    n_states: ClassVar[int] = 1
    v_max: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        if not self.n >= 1:
            raise ValueError(f"BoucWenParams.n must be >= 1, got {self.n!r}")



_I = slots(BoucWenParams)
_GAMMA, _BETA, _A, _N, _K0 = _I["gamma"], _I["beta"], _I["a"], _I["n"], _I["k0"]
_C0A, _C0B, _ALPHA_A, _ALPHA_B, _F0 = _I["c0a"], _I["c0b"], _I["alpha_a"], _I["alpha_b"], _I["f0"]


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eqs. (9)-(11): (F_mr, dy/dt, 0) with s0 = y."""
    n = p[_N]
    ay = abs(s0)
    if n == 2.0:
        ayn1 = ay
    else:
        ayn1 = ay ** (n - 1.0)
    # eq. (9) grouped as ż (A - β |y|^n) - (γ y |y|^(n-1)) |ż|, and eq. (10) with ż last: the
    # terms of y and z are formed while an RK4 stage still waits for its ż (the stage's latest
    # input), which then takes one operation each
    dy = fma(v, p[_A] - p[_BETA] * (ay * ayn1), -(p[_GAMMA] * (s0 * ayn1)) * abs(v))
    force = fma(fma(p[_C0B], u, p[_C0A]), v, fma(fma(p[_ALPHA_B], u, p[_ALPHA_A]), s0, fma(p[_K0], x, p[_F0])))
    return force, dy, 0.0


#: n = 2 (the paper's and ``auto_mr``'s) compiles as a constant: |y|^(n-1) = |y|, no power function
MODEL = DamperModel(BoucWenParams, rhs, "eqs. (9)-(11), Table 5", specialisations=(("n", 2.0),))
