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

import numpy as np
from numba import njit

from .._fma import fma

CODE = 4


@dataclass(frozen=True)
class BoucWenParams:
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

    def pack(self) -> np.ndarray:
        return np.array([CODE, self.gamma, self.beta, self.a, self.n, self.k0, self.c0a, self.c0b,
                         self.alpha_a, self.alpha_b, self.f0], dtype=np.float64)


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Eqs. (9)-(11): (F_mr, dy/dt, 0) with s0 = y."""
    n = p[4]
    ay = abs(s0)
    if n == 2.0:
        ayn1 = ay
    else:
        ayn1 = ay ** (n - 1.0)
    # eq. (9) grouped as ż (A - β |y|^n) - (γ y |y|^(n-1)) |ż|, and eq. (10) with ż last: the
    # terms of y and z are formed while an RK4 stage still waits for its ż (the stage's latest
    # input), which then takes one operation each
    dy = fma(v, p[3] - p[2] * (ay * ayn1), -(p[1] * (s0 * ayn1)) * abs(v))
    force = fma(fma(p[7], u, p[6]), v, fma(fma(p[9], u, p[8]), s0, fma(p[5], x, p[10])))
    return force, dy, 0.0
