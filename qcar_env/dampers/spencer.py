"""Modified Bouc-Wen MR damper of Spencer, Dyke, Sain & Carlson (1997), "Phenomenological
model for magnetorheological dampers", J. Eng. Mech. 123(3):230-238, eqs. (5)-(10), Table 1.

x is the damper displacement, y the internal displacement, z the evolutionary variable:

    F   = c_1 ẏ + k_1 (x - x_0)                                             (Spencer 5)
    ẏ   = [α z + c_0 ẋ + k_0 (x - y)] / (c_0 + c_1)                          (Spencer 7)
    ż   = -γ |ẋ - ẏ| z |z|^(n-1) - β (ẋ - ẏ) |z|^n + A (ẋ - ẏ)               (Spencer 6)
    α(u) = α_a + α_b u,  c_1(u) = c_1a + c_1b u,  c_0(u) = c_0a + c_0b u     (Spencer 8-10)

The accumulator preload -k_1 x_0 is a constant force absorbed in the static equilibrium about
which the quarter car is written, so only the stiffness k_1 x remains. The current-driver lag
u̇ = -η (u - v) of Spencer's eq. (11) is a core option for every damper (``voltage_lag``).

Stiffness. ∂ż/∂z ≈ -2(γ + β) z_ss |ẋ - ẏ| ≈ -9.35e4 |ẋ - ẏ| 1/s, far too stiff for RK4 at a 1 ms
step. Spencer's n = 2 and γ = β make (6) rate-independent and solvable in closed form along the
relative path s = ∫(ẋ - ẏ) dt:

    loading  (z ds >= 0):  dz/ds = A - (γ + β) z^2  ->  z = z_ss tanh(atanh(z_0/z_ss) + (A/z_ss) s)
    unloading (z ds < 0):  dz/ds = A                ->  z = z_0 + A s   (until z crosses 0)

with z_ss = sqrt(A/(γ+β)). The kernel integrates x, y and the vehicle with RK4 and evaluates z
at every stage as this exact map of the stage's relative path since the start of the sub-step
(``z_map``), so the stiff state never limits the step. This needs n = 2 and γ = β (Table 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class SpencerParams(Packed):
    """Spencer et al. 1997, Table 1, converted to SI (N, m, s, V).

    Attributes:
        alpha_a [N/m], alpha_b [N/m/V]; c0a [N s/m], c0b [N s/m/V]; k0 [N/m];
        c1a [N s/m], c1b [N s/m/V]; k1 [N/m]; gamma, beta [1/m^2]; a (dimensionless); n.
    """

    alpha_a: float = 14000.0
    alpha_b: float = 69500.0
    c0a: float = 2100.0
    c0b: float = 350.0
    k0: float = 4690.0
    c1a: float = 28300.0
    c1b: float = 295.0
    k1: float = 500.0
    gamma: float = 3.63e6
    beta: float = 3.63e6
    a: float = 301.0
    n: float = 2.0

    name: ClassVar[str] = "spencer"
    n_states: ClassVar[int] = 2
    v_max: ClassVar[float] = 2.25

    def __post_init__(self) -> None:
        if self.n != 2.0 or self.gamma != self.beta:
            raise ValueError("SpencerParams needs n = 2 and gamma = beta (the exact z update); "
                             f"got n={self.n!r}, gamma={self.gamma!r}, beta={self.beta!r}")
        if not (self.gamma > 0 and self.a > 0 and self.c0a > 0 and self.c1a > 0):
            raise ValueError("SpencerParams.gamma, a, c0a and c1a must be > 0")

    @property
    def z_ss(self) -> float:
        """Saturation value of the evolutionary variable z [m]."""
        return math.sqrt(self.a / (self.gamma + self.beta))



_I = slots(SpencerParams)
_ALPHA_A, _ALPHA_B, _C0A, _C0B, _K0 = _I["alpha_a"], _I["alpha_b"], _I["c0a"], _I["c0b"], _I["k0"]
_C1A, _C1B, _K1, _GAMMA, _BETA, _A = _I["c1a"], _I["c1b"], _I["k1"], _I["gamma"], _I["beta"], _I["a"]


@njit(cache=True, inline="always")
def z_map(p, z0, ds):
    """Exact solution of Spencer eq. (6) (n = 2, γ = β) after a relative path ds from z0."""
    a = p[_A]
    if ds == 0.0:
        return z0
    if z0 * ds < 0.0:
        zc = z0 + a * ds
        if zc * z0 > 0.0:
            return zc
        ds = ds + z0 / a
        z0 = 0.0
    z_ss = math.sqrt(a / (p[_GAMMA] + p[_BETA]))
    r = abs(z0) / z_ss
    if r > 1.0 - 1e-15:
        r = 1.0 - 1e-15
    zz = z_ss * math.tanh(math.atanh(r) + (a / z_ss) * abs(ds))
    return zz if ds > 0.0 else -zz


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    """Spencer eqs. (5), (7): (F, dy/dt, 0) with s0 = y, s1 = z (z is advanced by ``z_map``)."""
    alpha = p[_ALPHA_A] + p[_ALPHA_B] * u
    c0 = p[_C0A] + p[_C0B] * u
    c1 = p[_C1A] + p[_C1B] * u
    dy = (alpha * s1 + c0 * v + p[_K0] * (x - s0)) / (c0 + c1)
    return c1 * dy + p[_K1] * x, dy, 0.0


MODEL = DamperModel(SpencerParams, rhs, "Spencer et al. 1997, eqs. (5)-(7), their Table 1", stage_map=z_map)
