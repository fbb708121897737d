"""The physics behind the reproduction's verdicts: small-amplitude modes of the kernel's
linearised right-hand side, the parameter-table numbers of the physics notes, and the dampers'
hysteresis loops under a prescribed stroke."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .paper import HYST_AMPLITUDE, HYST_FREQUENCY, HYST_VOLTAGES, MODELS, VOLTAGE

__all__ = ["linear_modes", "physics_notes", "hysteresis_loops", "hysteresis_peaks"]


def linear_modes(damper: str, wiring: str, voltage: float = VOLTAGE, eps: float = 1e-7) -> list[dict[str, float]]:
    """Small-amplitude modes about rest: eigenvalues of the Jacobian of the kernel's own
    right-hand side (``qcar_env.kernel.rhs_at``, central differences), oscillatory pairs only.

    Valid only for strokes where the damper is in its linear regime (Bingham |ż| << v_eps,
    Dahl stroke << 1/ρ, LuGre stroke << y_ss, Bouc-Wen |y| << sqrt(A/γ))."""
    from qcar_env.config import EnvConfig
    from qcar_env.linear import jacobian

    J = jacobian(EnvConfig.from_dict(damper=damper, damper_input=wiring), float(voltage), eps)
    lam = np.linalg.eigvals(J)
    lam = lam[np.imag(lam) > 1e-9]
    lam = lam[np.argsort(np.abs(lam))]
    return [{"f_n_hz": float(abs(x) / (2 * math.pi)), "f_d_hz": float(np.imag(x) / (2 * math.pi)),
             "zeta": float(-np.real(x) / abs(x))} for x in lam]


def physics_notes() -> dict[str, float]:
    """Numbers behind the physical explanations in claims.md (from the parameter tables)."""
    from qcar_env.dampers import BoucWenParams, DahlParams, LuGreParams, BinghamParams
    from qcar_env.params import VehicleParams

    v = VehicleParams()
    bw = BoucWenParams()
    alpha5 = bw.alpha_a + bw.alpha_b * VOLTAGE
    c05 = bw.c0a + bw.c0b * VOLTAGE
    k_bw = alpha5 * bw.a + bw.k0
    dahl = DahlParams()
    lg = LuGreParams()
    bg = BinghamParams()
    return {
        "bw_alpha_5V": alpha5, "bw_c0_5V": c05, "bw_small_stroke_stiffness": k_bw,
        "bw_y_saturation": math.sqrt(bw.a / (bw.gamma + bw.beta)),
        "bw_stiffness_over_ks": k_bw / v.k_s,
        "locked_mode_hz": math.sqrt(v.k_u / (v.m_s + v.m_u)) / (2 * math.pi),
        "passive_body_hz": math.sqrt(v.k_s * v.k_u / (v.k_s + v.k_u) / v.m_s) / (2 * math.pi),
        "dahl_friction_5V": dahl.k_wa + dahl.k_wb * VOLTAGE, "dahl_stroke": 1.0 / dahl.rho,
        "dahl_small_stroke_stiffness": (dahl.k_wa + dahl.k_wb * VOLTAGE) * dahl.rho,
        "lugre_sigma1": lg.sigma1, "lugre_y_ss_range": lg.f_c / lg.sigma0,
        "bingham_fc_5V": bg.fc_a + bg.fc_b * VOLTAGE, "bingham_small_velocity_damping": (bg.fc_a + bg.fc_b * VOLTAGE) / bg.v_eps,
        "critical_damping_body": 2 * math.sqrt(v.k_s * v.m_s),
        "sprung_bw_step_level": v.k_s * 0.075 / (v.k_s + k_bw),
    }


def hysteresis_loops(damper: str, amplitude: float = HYST_AMPLITUDE, frequency: float = HYST_FREQUENCY,
                     voltages: Sequence[float] = HYST_VOLTAGES, cycles: int = 3, dt: float = 1e-4
                     ) -> tuple[np.ndarray, np.ndarray, dict[float, np.ndarray]]:
    """(z, dz/dt, {voltage: F}) over the last of ``cycles`` cycles of z = A sin(2 pi f t), from
    :func:`qcar_env.dampers.response` (the model's compiled right-hand side, states from zero)."""
    from qcar_env.dampers import hysteresis

    return hysteresis(damper, amplitude, frequency, voltages, cycles=cycles, last=1, dt=dt)


def hysteresis_peaks() -> dict[str, dict[str, float]]:
    """Peak |F_mr| [N] of each model over the hysteresis stroke, per voltage."""
    return {d: {f"{u:g} V": float(np.max(np.abs(f))) for u, f in hysteresis_loops(d)[2].items()} for d in MODELS}

