"""Classical semi-active suspension controllers with one policy interface (docs/controllers.md).

Every controller is an object with

* ``signals``: the observation signals it reads (names from :data:`qcar_env.config.OBSERVABLE`,
  for the physical ``relative`` damper wiring; ``signals_for(cfg)`` gives them for any config),
* ``bind(obs_names, cfg)``: maps the names to observation columns and computes everything that
  depends on the env (v_max, the damper's damping range, the LQR gain); raises ValueError naming a
  needed signal that the observation lacks,
* ``reset(num_envs)``: clears the per-env controller state (PID integrator),
* ``act(obs)``: (N, n_obs) observations -> (N,) commands in volts (or in [-1, 1] when the env
  uses ``normalized_action``), vectorised over the N envs.

so it can drive ``QuarterCarMR-v0`` (``env.step(agent.act(obs[None]))``: a (1,) action), the vector env and
:func:`qcar_env.simulation.rollout` (which calls ``reset`` and ``act``).

Each law's source is its class's ``citation`` (skyhook: Karnopp, Crosby & Harwood 1974; the
others in docs/controllers.md), with ż_def the damper's input
velocity (``dtravel`` = ż_s - ż_u for the physical ``relative`` wiring, ``dz_s`` for the paper's
``sprung`` wiring). Each law decides either an on-off level {v_low, v_high} (v_high defaults to
v_max) or a damping level c in [c_min, c_max], mapped linearly to a voltage,

    v = v_max (c - c_min) / (c_max - c_min),

where c_min / c_max are the damper's equivalent viscous damping at 0 V and v_max: the
least-squares slope of force against velocity over the last two cycles of a reference sine of
relative displacement (``ref_amplitude`` m at ``ref_frequency`` Hz, three cycles), driven through
:func:`qcar_env.dampers.response`, the kernel's own damper equations.

Gains have documented dataclass defaults, overridden by ``configs/agents/controllers.yaml``, then
by a named setting of that file (``settings: auto:``, ``make_agent(name, setting="auto")``, a
benchmark suite's ``gains: auto``) and then by keyword overrides:
``make_agent("skyhook_continuous", zeta_sky=1.0)``. Unknown keys raise
ValueError naming the valid ones. The registry is extensible: ``register_agent(name, factory)``
(or ``pattern=`` for a family of names such as ``fixed_<v>v``).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping, Sequence

import numpy as np
import yaml

from qcar_env.config import CONFIG_DIR, OBSERVABLE, EnvConfig

__all__ = [
    "Controller", "Passive", "FixedVoltage", "SkyhookOnOff", "SkyhookContinuous", "Groundhook", "Hybrid",
    "ADD", "SHADD", "PID", "ClippedOptimal", "make_agent", "register_agent", "agent_names", "is_registered",
    "damping_range", "linearize", "lqr_gain", "load_gains", "gain_settings", "setting_gains", "GAINS_FILE",
    "SETTINGS_KEY", "CLASSICAL_AGENTS",
]

#: gains file read by :func:`make_agent` (one mapping per agent name)
GAINS_FILE = CONFIG_DIR / "agents" / "controllers.yaml"


# --------------------------------------------------------------------------- helpers
@lru_cache(maxsize=64)
def _damping_cached(damper_key: str, v_max: float, amplitude: float, frequency: float) -> tuple[float, float]:
    import json

    from qcar_env.dampers import hysteresis, make_damper

    _, v, forces = hysteresis(make_damper(json.loads(damper_key)), amplitude, frequency, (0.0, v_max), last=2,
                              samples_per_cycle=200)
    out = [float(np.polyfit(v, f, 1)[0]) for f in forces.values()]
    return out[0], out[1]


def damping_range(damper: Any, v_max: float, amplitude: float = 0.02, frequency: float = 1.5) -> tuple[float, float]:
    """(c_min, c_max) [N s/m]: the damper's equivalent viscous damping at 0 V and ``v_max``.

    The slope of the least-squares line of force against velocity over the last two of three
    cycles of a relative displacement ``amplitude``·sin(2π·``frequency``·t), computed by
    :func:`qcar_env.dampers.response`. For a loop F = c·v + k·x + (odd hysteresis) over whole
    cycles this equals the energy-equivalent damping E/(π ω X²).
    """
    import json

    from qcar_env.dampers import make_damper

    d = make_damper(damper)
    key = json.dumps({"model": d.name, **asdict(d)}, sort_keys=True)
    return _damping_cached(key, float(v_max), float(amplitude), float(frequency))


def linearize(vehicle: Any, cfg: EnvConfig | None = None, eps: float = 1e-6) -> dict[str, np.ndarray]:
    """Linearised quarter car from the kernel's right-hand side (no second copy of eq. (1)).

    Central finite differences of :func:`qcar_env.kernel.rhs_at` at the zero state, with the
    vehicle's plant row (:func:`qcar_env.batch.plant_row`) and the ``passive`` damper row (no MR
    damper), so the MR force is left out of the model and becomes the control input. Returns
    ``A`` (4x4) on x = [z_s, z_u, ż_s, ż_u], ``B`` (4,) for an actuator force U_c (+ on the body,
    - on the wheel; an MR force F acts as U_c = -F), ``Gr`` and ``Gdr`` (4,) for the road height
    r and velocity ṙ.
    """
    from qcar_env.linear import linearize as kernel_linearize

    ss = kernel_linearize(vehicle, cfg if cfg is not None else EnvConfig(vehicle=vehicle), eps)
    return {"A": ss.a, "B": ss.b_u[:, 0], "Gr": ss.b_r[:, 0], "Gdr": ss.b_r[:, 1]}


#: ξ = T x + [0, -r, 0, 0]: ξ = [z_s - z_u (travel), z_u - r (tyre deflection), ż_s, ż_u]
_T = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def lqr_gain(vehicle: Any, q_acc: float, q_travel: float, q_tyre: float, q_vel: float, r_force: float,
             cfg: EnvConfig | None = None) -> dict[str, np.ndarray]:
    """LQR state feedback U_c = -K ξ on ξ = [travel, z_u - r, ż_s, ż_u] of the linearised model.

    The road height enters eq. (1) only through z_u - r (checked: A[:, :2]·[1, 1] + Gr = 0), so
    ξ' = Ā ξ + B̄ U_c + Ē ṙ with Ā = T A T⁻¹, B̄ = T B. Cost ∫ q_acc z̈_s² + q_travel ξ₀² +
    q_tyre ξ₁² + q_vel ż_s² + r_force U_c² dt, with z̈_s = a·ξ + b·U_c (the cross term is kept),
    solved by :func:`scipy.linalg.solve_continuous_are`. Returns K (4,), Ā, B̄ and the
    closed-loop matrix Ā - B̄K.
    """
    from scipy.linalg import solve_continuous_are

    lin = linearize(vehicle, cfg)
    A, B, Gr = lin["A"], lin["B"], lin["Gr"]
    if not np.allclose(A[:, :2] @ np.ones(2) + Gr, 0.0, atol=1e-6 * np.abs(A).max()):
        raise ValueError("the kernel's road input is not translation invariant; cannot use tyre-deflection coordinates")
    Ti = np.linalg.inv(_T)
    Ab = _T @ A @ Ti
    Bb = (_T @ B).reshape(4, 1)
    a = Ab[2].reshape(4, 1)
    b = float(Bb[2, 0])
    Q = q_acc * (a @ a.T) + np.diag([q_travel, q_tyre, q_vel, 0.0])
    R = np.array([[r_force + q_acc * b * b]])
    N = q_acc * b * a
    P = solve_continuous_are(Ab, Bb, Q, R, s=N)
    K = np.linalg.solve(R, Bb.T @ P + N.T).ravel()
    return {"K": K, "A": Ab, "B": Bb.ravel(), "closed_loop": Ab - Bb @ K.reshape(1, 4)}


def _damper_velocity_signal(cfg: EnvConfig | None) -> str:
    """The damper's input velocity ż_def: dtravel (relative wiring) or dz_s (paper's sprung wiring)."""
    return "dz_s" if cfg is not None and cfg.damper_input == "sprung" else "dtravel"


# --------------------------------------------------------------------------- base class
@dataclass(frozen=True)
class NoGains:
    """No gains."""


class Controller:
    """Base class: signal binding, damping-range calibration and the volts/normalised mapping.

    Subclasses set ``name``, ``gains_class``, ``base_signals`` (using ``"v_def"`` for the damper
    input velocity) and implement ``_volts(obs) -> (N,) volts``.
    """

    name: str = "controller"
    description: ClassVar[str] = ""
    citation: ClassVar[str] = ""
    gains_class: ClassVar[type] = NoGains
    base_signals: ClassVar[tuple[str, ...]] = ()
    #: the env damper this row must use (``"passive"`` for the passive suspension), None: the suite's
    damper: str | None = None
    #: True for constant-voltage rows (figures group them with the paper's model comparison)
    constant: ClassVar[bool] = False

    def __init__(self, gains: Any = None, name: str | None = None) -> None:
        self.gains = gains if gains is not None else self.gains_class()
        if name is not None:
            self.name = name
        self._idx: dict[str, int] = {}
        self._cfg: EnvConfig | None = None
        self.v_max = 5.0
        self.c_min = 0.0
        self.c_max = 0.0
        self._normalized = False
        self._n = 0

    # --- signals
    def signals_for(self, cfg: EnvConfig | None = None) -> tuple[str, ...]:
        """The observation signals this controller reads under ``cfg``'s damper wiring."""
        v_def = _damper_velocity_signal(cfg)
        out: list[str] = []
        for s in self.base_signals:
            s = v_def if s == "v_def" else s
            if s not in out:
                out.append(s)
        return tuple(out)

    @property
    def signals(self) -> tuple[str, ...]:
        return self.signals_for(self._cfg)

    def _col(self, obs: np.ndarray, name: str) -> np.ndarray:
        if name == "v_def":
            name = _damper_velocity_signal(self._cfg)
        return obs[:, self._idx[name]].astype(np.float64)

    # --- interface
    def bind(self, obs_names: Sequence[str], cfg: EnvConfig) -> None:
        """Map observation names to columns and set up everything that depends on ``cfg``."""
        names = list(obs_names)
        need = self.signals_for(cfg)
        for s in need:
            if s not in OBSERVABLE:
                raise ValueError(f"{self.name}: unknown signal {s!r}; valid signals: {list(OBSERVABLE)}")
            if s not in names:
                raise ValueError(f"{self.name} needs the observation signal {s!r}, which the observation "
                                 f"{names} lacks; add it to the env's `observation`")
        self._idx = {s: names.index(s) for s in need}
        self._cfg = cfg
        self.v_max = cfg.voltage_max
        self._normalized = bool(cfg.normalized_action)
        self._setup(cfg)

    def _setup(self, cfg: EnvConfig) -> None:
        pass

    def _calibrate(self, cfg: EnvConfig) -> None:
        g = self.gains
        self.c_min, self.c_max = damping_range(cfg.damper, self.v_max, g.ref_amplitude, g.ref_frequency)

    def reset(self, num_envs: int) -> None:
        self._n = int(num_envs)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(N, n_obs) observations -> (N,) commands: volts, or [-1, 1] for ``normalized_action``."""
        if self._cfg is None:
            raise RuntimeError(f"{self.name}: call bind(obs_names, cfg) before act()")
        obs = np.asarray(obs)
        if obs.ndim == 1:
            obs = obs[None, :]
        v = np.clip(np.asarray(self._volts(obs), dtype=np.float64).reshape(obs.shape[0]), 0.0, self.v_max)
        if self._normalized:
            return 2.0 * v / self.v_max - 1.0
        return v

    __call__ = act

    def _volts(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # --- voltage mappings
    def _onoff(self, high: np.ndarray) -> np.ndarray:
        g = self.gains
        hi = self.v_max if g.v_high is None else float(g.v_high)
        return np.where(high, hi, float(g.v_low))

    def _from_damping(self, c: np.ndarray) -> np.ndarray:
        """Damping level c [N s/m] -> volts, linear between (c_min, 0 V) and (c_max, v_max)."""
        span = self.c_max - self.c_min
        if not span > 1e-9:
            # voltage has no effect on this damper (e.g. passive): high for any demand above c_min
            return np.where(c > self.c_min, self.v_max, 0.0)
        return np.clip((c - self.c_min) / span, 0.0, 1.0) * self.v_max

    def _from_force(self, f_des: np.ndarray, v_def: np.ndarray) -> np.ndarray:
        """Desired damper force (same sign convention as the measured ``force``: positive resists a
        positive ż_def) -> volts: c = clip(f_des / ż_def, c_min, c_max) when f_des·ż_def > 0, else
        c_min (0 V)."""
        ok = (f_des * v_def) > 0.0
        safe = np.where(ok, v_def, 1.0)
        c = np.where(ok, f_des / safe, self.c_min)
        return self._from_damping(np.clip(c, self.c_min, self.c_max))

    def describe(self) -> dict[str, Any]:
        """Name, gains and the bound damping range (for results.json)."""
        d: dict[str, Any] = {"name": self.name, "class": type(self).__name__, "gains": asdict(self.gains)}
        if self.damper is not None:
            d["damper"] = self.damper
        return d

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gains={self.gains})"


def _sky_damping(cfg: EnvConfig, zeta: float) -> float:
    """2 ζ sqrt(k_s m_s): skyhook damping giving the body mode a damping ratio ζ on its spring."""
    v = cfg.vehicle
    return 2.0 * zeta * math.sqrt(v.k_s * v.m_s)


# --------------------------------------------------------------------------- passive / fixed
class Passive(Controller):
    """The passive suspension of eq. (1): the env is built with damper ``passive`` (no MR
    damper); the action is irrelevant (0 V)."""

    name = "passive"
    description = "passive suspension, eq. (1): no MR damper (k_s, c_s only)"
    citation = "Eshkabilov, eq. (1)"
    damper = "passive"
    constant = True

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(obs.shape[0])


@dataclass(frozen=True)
class FixedGains:
    """voltage: the constant command [V]; None = the env's v_max."""

    voltage: float | None = 0.0


class FixedVoltage(Controller):
    """A constant voltage (the paper's comparison runs every MR model at 5 V)."""

    name = "fixed"
    description = "constant voltage"
    citation = "Eshkabilov, section 4 (5 V)"
    gains_class = FixedGains
    constant = True

    def _setup(self, cfg: EnvConfig) -> None:
        v = self.v_max if self.gains.voltage is None else float(self.gains.voltage)
        if not (math.isfinite(v) and 0.0 <= v <= self.v_max + 1e-12):
            raise ValueError(f"{self.name}: voltage {v:g} V is outside [0, v_max = {self.v_max:g} V] of this env")
        self._v = v

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        return np.full(obs.shape[0], self._v)


# --------------------------------------------------------------------------- on-off laws
@dataclass(frozen=True)
class OnOffGains:
    """v_low / v_high: the two voltage levels [V]; v_high None = the env's v_max."""

    v_low: float = 0.0
    v_high: float | None = None


class SkyhookOnOff(Controller):
    """On-off skyhook: high if ż_s·ż_def >= 0, else low."""

    name = "skyhook_onoff"
    description = "on-off skyhook: high if ż_s·ż_def >= 0"
    citation = "Karnopp, Crosby & Harwood 1974, ASME J. Eng. Ind. 96(2):619-626"
    gains_class = OnOffGains
    base_signals = ("dz_s", "v_def")

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        return self._onoff(self._col(obs, "dz_s") * self._col(obs, "v_def") >= 0.0)


class Groundhook(Controller):
    """On-off groundhook: high if -ż_u·ż_def >= 0, else low."""

    name = "groundhook"
    description = "on-off groundhook: high if -ż_u·ż_def >= 0"
    citation = "Valášek, Novák, Šika & Vaculín 1997, Vehicle System Dynamics 27(5-6):289-303 (groundhook)"
    gains_class = OnOffGains
    base_signals = ("dz_u", "v_def")

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        return self._onoff(-self._col(obs, "dz_u") * self._col(obs, "v_def") >= 0.0)


class ADD(Controller):
    """Acceleration-driven damper: high if z̈_s·ż_def > 0, else low."""

    name = "add"
    description = "acceleration-driven damper: high if z̈_s·ż_def > 0"
    citation = "Savaresi, Silani & Bittanti 2005, ASME J. Dyn. Syst. Meas. Control 127(2):218-229"
    gains_class = OnOffGains
    base_signals = ("ddz_s", "v_def")

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        return self._onoff(self._col(obs, "ddz_s") * self._col(obs, "v_def") > 0.0)


@dataclass(frozen=True)
class SHADDGains:
    """crossover_hz: f_c = 1/(2π α) [Hz]; for a harmonic motion ż_s² - α²z̈_s² <= 0 above f_c, so the
    law is ADD above f_c and skyhook below; v_low / v_high as for the on-off laws."""

    crossover_hz: float = 1.5
    v_low: float = 0.0
    v_high: float | None = None


class SHADD(Controller):
    """Mixed skyhook-ADD: with α = 1/(2π f_c), high if (ż_s² - α²z̈_s² <= 0 and z̈_s·ż_def > 0) or
    (ż_s² - α²z̈_s² > 0 and ż_s·ż_def > 0), else low."""

    name = "sh_add"
    description = "mixed skyhook-ADD, crossover f_c"
    citation = "Savaresi & Spelta 2007, ASME J. Dyn. Syst. Meas. Control 129(4):382-392"
    gains_class = SHADDGains
    base_signals = ("dz_s", "ddz_s", "v_def")

    def _setup(self, cfg: EnvConfig) -> None:
        if not self.gains.crossover_hz > 0:
            raise ValueError(f"sh_add: crossover_hz must be > 0, got {self.gains.crossover_hz!r}")

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        alpha = 1.0 / (2.0 * math.pi * float(self.gains.crossover_hz))
        dzs, ddzs, vd = self._col(obs, "dz_s"), self._col(obs, "ddz_s"), self._col(obs, "v_def")
        sky_branch = dzs * dzs - alpha * alpha * ddzs * ddzs > 0.0
        high = np.where(sky_branch, dzs * vd > 0.0, ddzs * vd > 0.0)
        return self._onoff(high)


# --------------------------------------------------------------------------- continuous laws
@dataclass(frozen=True)
class SkyContGains:
    """c_sky [N s/m] (None: 2·zeta_sky·sqrt(k_s m_s)); zeta_sky; ref_amplitude [m] / ref_frequency
    [Hz]: the reference sine of the c_min/c_max calibration."""

    c_sky: float | None = None
    zeta_sky: float = 0.7
    ref_amplitude: float = 0.02
    ref_frequency: float = 1.5


class SkyhookContinuous(Controller):
    """Clipped continuous skyhook: if ż_s·ż_def > 0, c = clip(c_sky·ż_s/ż_def, c_min, c_max),
    else c_min; c mapped linearly to volts."""

    name = "skyhook_continuous"
    description = "continuous (clipped) skyhook, c = clip(c_sky ż_s/ż_def)"
    citation = "Sammier, Sename & Dugard 2003, Vehicle System Dynamics 39(4):279-308"
    gains_class = SkyContGains
    base_signals = ("dz_s", "v_def")

    def _setup(self, cfg: EnvConfig) -> None:
        self._calibrate(cfg)
        g = self.gains
        self.c_sky = float(g.c_sky) if g.c_sky is not None else _sky_damping(cfg, g.zeta_sky)

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        dzs, vd = self._col(obs, "dz_s"), self._col(obs, "v_def")
        return self._from_force(self.c_sky * dzs, vd)


@dataclass(frozen=True)
class HybridGains:
    """gain G [N s/m] (None: 2·zeta·sqrt(k_s m_s)); alpha: skyhook share in [0, 1]; zeta;
    ref_amplitude / ref_frequency as for skyhook_continuous. With ż_def = ż_s - ż_u > 0 at least
    one of σ_sky, σ_gnd is active, and with α = 0.5 the demand is at least G/2·ż_def: a large G
    then pins the damper at c_max. The defaults (α = 0.8, G = 0.7 sqrt(k_s m_s), 9.9 kN s/m on
    the paper's car) keep the law modulating inside the Bouc-Wen range (4.4-6.6 kN s/m)."""

    gain: float | None = None
    alpha: float = 0.8
    zeta: float = 0.35
    ref_amplitude: float = 0.02
    ref_frequency: float = 1.5


class Hybrid(Controller):
    """Hybrid skyhook-groundhook: F = G[α σ_sky + (1-α) σ_gnd], σ_sky = ż_s if ż_s·ż_def > 0 else
    0, σ_gnd = -ż_u if -ż_u·ż_def > 0 else 0; c = clip(F/ż_def, c_min, c_max) -> volts."""

    name = "hybrid"
    description = "hybrid skyhook-groundhook"
    citation = "Goncalves & Ahmadian 2003, Shock and Vibration 10(1):59-69"
    gains_class = HybridGains
    base_signals = ("dz_s", "dz_u", "v_def")

    def _setup(self, cfg: EnvConfig) -> None:
        self._calibrate(cfg)
        g = self.gains
        if not 0.0 <= g.alpha <= 1.0:
            raise ValueError(f"hybrid: alpha must be in [0, 1], got {g.alpha!r}")
        self.G = float(g.gain) if g.gain is not None else _sky_damping(cfg, g.zeta)

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        dzs, dzu, vd = self._col(obs, "dz_s"), self._col(obs, "dz_u"), self._col(obs, "v_def")
        a = float(self.gains.alpha)
        s_sky = np.where(dzs * vd > 0.0, dzs, 0.0)
        s_gnd = np.where(-dzu * vd > 0.0, -dzu, 0.0)
        return self._from_force(self.G * (a * s_sky + (1.0 - a) * s_gnd), vd)


@dataclass(frozen=True)
class PIDGains:
    """PID on the body velocity (set-point 0). kp [N s/m] (None: 2·zeta·sqrt(k_s m_s)), ki [N/m],
    kd [N s²/m]; tau_i [s]: leak of the integrator (None: no leak); i_limit [m]: clamp of the
    integrator state; zeta; ref_amplitude / ref_frequency as for skyhook_continuous."""

    kp: float | None = None
    ki: float = 80000.0
    kd: float = 0.0
    tau_i: float | None = 2.0
    i_limit: float = 0.05
    zeta: float = 0.7
    ref_amplitude: float = 0.02
    ref_frequency: float = 1.5


class PID(Controller):
    """PID on the body velocity: e = -ż_s, U = kp e + ki I + kd ė with I' = e - I/tau_i (clamped to
    ±i_limit) and ė = -z̈_s from the accelerometer; U is the force wanted on the body, so the
    damper force wanted is F = -U, mapped like skyhook_continuous (c = clip(F/ż_def, c_min, c_max)
    when F·ż_def > 0, else c_min; c linear to volts). With ki = kd = 0 this is skyhook_continuous."""

    name = "pid"
    description = "PID on body velocity, force demand -> clipped damping -> volts"
    citation = "Eshkabilov, section 5 (planned PID); mapping as Sammier et al. 2003"
    gains_class = PIDGains
    base_signals = ("dz_s", "ddz_s", "v_def")

    def _setup(self, cfg: EnvConfig) -> None:
        self._calibrate(cfg)
        g = self.gains
        self.kp = float(g.kp) if g.kp is not None else _sky_damping(cfg, g.zeta)
        self.dt = cfg.control_dt
        self._i = np.zeros(self._n)

    def reset(self, num_envs: int) -> None:
        super().reset(num_envs)
        self._i = np.zeros(int(num_envs))

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        g = self.gains
        dzs, ddzs, vd = self._col(obs, "dz_s"), self._col(obs, "ddz_s"), self._col(obs, "v_def")
        if self._i.shape[0] != obs.shape[0]:
            self._i = np.zeros(obs.shape[0])
        e = -dzs
        leak = 0.0 if g.tau_i is None else self._i / float(g.tau_i)
        self._i = np.clip(self._i + self.dt * (e - leak), -g.i_limit, g.i_limit)
        u = self.kp * e + g.ki * self._i + g.kd * (-ddzs)
        return self._from_force(-u, vd)


@dataclass(frozen=True)
class AdaptivePIDGains(PIDGains):
    """PID gains (kp, ki, kd as for ``pid``: their start values) and their adaptation: gamma
    [1/s] the rate of the normalised MIT rule, sigma [1/s] the leak back to the start values,
    g_min / g_max the bounds of each gain relative to its start value, tau_rms [s] the time
    constant of the running r.m.s. values that normalise the rule."""

    gamma: float = 1.0
    sigma: float = 0.5
    g_min: float = 0.1
    g_max: float = 10.0
    tau_rms: float = 1.0


class AdaptivePID(PID):
    """Self-tuning PID (the paper's planned next step, its ref. [7]): the ``pid`` law with its three
    gains θ_j = g_j θ0_j adapted on line by the MIT rule (gradient descent on e²/2, the force
    demand raising the body's velocity error's decay), normalised and with σ-modification:

        g_j' = gamma (e φ_j) / (e_rms φ_j,rms + ε) - sigma (g_j - 1),  g_j in [g_min, g_max],

    φ = (e, I, ė) the regressor of U = kp e + ki I + kd ė, e = -ż_s, and the r.m.s. values running
    means of e² and φ_j² over tau_rms (Åström & Wittenmark, Adaptive Control, 2nd ed. 1995,
    sec. 5.2 (MIT rule) and 11.2 (σ-modification)). The gains start from θ0 at every reset."""

    name = "adaptive_pid"
    description = "self-tuning PID (normalised MIT rule with sigma-modification) on body velocity"
    citation = "Eshkabilov, section 5 (ref. [7], adaptive PID); Astrom & Wittenmark 1995, 5.2 and 11.2"
    gains_class = AdaptivePIDGains

    def _setup(self, cfg: EnvConfig) -> None:
        super()._setup(cfg)
        g = self.gains
        for k in ("gamma", "sigma", "tau_rms", "g_min", "g_max"):
            if not (math.isfinite(getattr(g, k)) and getattr(g, k) >= 0):
                raise ValueError(f"adaptive_pid: {k} must be a finite number >= 0, got {getattr(g, k)!r}")
        if not 0 < g.g_min <= 1 <= g.g_max:
            raise ValueError(f"adaptive_pid: need 0 < g_min <= 1 <= g_max, got {g.g_min}, {g.g_max}")
        if not g.tau_rms > 0:
            raise ValueError("adaptive_pid: tau_rms must be > 0")
        self.theta0 = np.array([self.kp, g.ki, g.kd])
        self._adapt_state(self._n)

    def _adapt_state(self, n: int) -> None:
        self._g = np.ones((n, 3))
        self._ms = np.zeros((n, 4))  # running means of e², then of each φ_j²

    def reset(self, num_envs: int) -> None:
        super().reset(num_envs)
        self._adapt_state(int(num_envs))

    @property
    def relative_gains(self) -> np.ndarray:
        """The gains g_j = θ_j / θ0_j of every env (n, 3): kp, ki, kd."""
        return self._g.copy()

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        g = self.gains
        dzs, ddzs, vd = self._col(obs, "dz_s"), self._col(obs, "ddz_s"), self._col(obs, "v_def")
        n = obs.shape[0]
        if self._i.shape[0] != n:
            self._i = np.zeros(n)
        if self._g.shape[0] != n:
            self._adapt_state(n)
        e = -dzs
        leak = 0.0 if g.tau_i is None else self._i / float(g.tau_i)
        self._i = np.clip(self._i + self.dt * (e - leak), -g.i_limit, g.i_limit)
        phi = np.stack([e, self._i, -ddzs], axis=1)
        a = min(self.dt / g.tau_rms, 1.0)
        self._ms += a * (np.concatenate([e[:, None] ** 2, phi ** 2], axis=1) - self._ms)
        rms = np.sqrt(self._ms)
        rule = e[:, None] * phi / (rms[:, :1] * rms[:, 1:] + 1e-12)
        self._g = np.clip(self._g + self.dt * (g.gamma * rule - g.sigma * (self._g - 1.0)), g.g_min, g.g_max)
        theta = self._g * self.theta0
        u = (theta * phi).sum(axis=1)
        return self._from_force(-u, vd)


# --------------------------------------------------------------------------- clipped optimal
@dataclass(frozen=True)
class ClippedOptimalGains:
    """LQR weights on ξ = [travel, z_u - r, ż_s, ż_u]: q_acc [(m/s²)⁻²], q_travel [m⁻²], q_tyre
    [m⁻²], q_vel [(m/s)⁻²], r_force [N⁻²]; v_low / v_high the two voltage levels."""

    q_acc: float = 1.0
    q_travel: float = 400.0
    q_tyre: float = 0.0
    q_vel: float = 100.0
    r_force: float = 1e-9
    v_low: float = 0.0
    v_high: float | None = None


class ClippedOptimal(Controller):
    """Clipped-optimal control: LQR on the linearised quarter car (kernel-derived A, B) gives the
    desired damper force f_c = K ξ (U_c = -K ξ on the body, F = -U_c); v = v_high if
    (f_c - f)·f > 0 else v_low, f the measured damper force."""

    name = "clipped_optimal"
    description = "clipped-optimal: LQR force demand, v = v_max H((f_c - f) f)"
    citation = "Dyke, Spencer, Sain & Carlson 1996, Smart Mater. Struct. 5:565-575"
    gains_class = ClippedOptimalGains
    base_signals = ("travel", "z_u", "road", "dz_s", "dz_u", "force")

    def _setup(self, cfg: EnvConfig) -> None:
        g = self.gains
        for k in ("q_acc", "q_travel", "q_tyre", "q_vel"):
            if not getattr(g, k) >= 0:
                raise ValueError(f"clipped_optimal: {k} must be >= 0, got {getattr(g, k)!r}")
        if not g.r_force > 0 and not g.q_acc > 0:
            raise ValueError("clipped_optimal: need r_force > 0 or q_acc > 0 for a well-posed LQR")
        self.lqr = lqr_gain(cfg.vehicle, g.q_acc, g.q_travel, g.q_tyre, g.q_vel, g.r_force, cfg)
        self.K = self.lqr["K"]

    def desired_force(self, obs: np.ndarray) -> np.ndarray:
        xi = np.stack([self._col(obs, "travel"), self._col(obs, "z_u") - self._col(obs, "road"),
                       self._col(obs, "dz_s"), self._col(obs, "dz_u")], axis=1)
        return xi @ self.K

    def _volts(self, obs: np.ndarray) -> np.ndarray:
        f_c = self.desired_force(obs)
        f = self._col(obs, "force")
        return self._onoff((f_c - f) * f > 0.0)


# --------------------------------------------------------------------------- registry
Factory = Callable[..., Any]
_REGISTRY: dict[str, tuple[Factory, str]] = {}
_PATTERNS: list[tuple[re.Pattern[str], str, Factory, str]] = []


def register_agent(name: str, factory: Factory, *, pattern: str | None = None, description: str = "",
                   overwrite: bool = False) -> None:
    """Add an agent to the registry.

    ``factory(**overrides)`` returns a policy object (``signals``, ``bind``, ``reset``, ``act``;
    optional ``damper``, ``describe()``). With ``pattern`` (a regular expression matched against
    the whole name) ``name`` is the family's display form (e.g. ``fixed_<v>v``) and the factory is
    called as ``factory(match, **overrides)``. Registering an existing name raises unless
    ``overwrite``. This is the hook the RL rows (``ppo``, ``sac``) use: a module listed under a
    benchmark suite's ``plugins:`` calls it at import. The benchmark's config hash covers what
    ``describe()`` returns, so an RL agent should report its model file and a hash of it there.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("agent name must be a non-empty string")
    if pattern is None:
        if name in _REGISTRY and not overwrite:
            raise ValueError(f"agent {name!r} is already registered")
        _REGISTRY[name] = (factory, description)
    else:
        if any(p[1] == name for p in _PATTERNS):
            if not overwrite:
                raise ValueError(f"agent family {name!r} is already registered")
            _PATTERNS[:] = [p for p in _PATTERNS if p[1] != name]
        _PATTERNS.append((re.compile(pattern), name, factory, description))


def agent_names() -> list[str]:
    """Registered names (families in their display form, e.g. ``fixed_<v>v``)."""
    return list(_REGISTRY) + [p[1] for p in _PATTERNS]


def is_registered(name: str) -> bool:
    return name in _REGISTRY or any(p[0].fullmatch(name) for p in _PATTERNS)


#: the reserved top-level key of the gains file: setting name -> agent name -> gain overrides
SETTINGS_KEY = "settings"


def _read_gains_file(path: str | Path | None) -> tuple[Path, dict[str, Any]]:
    p = Path(path) if path is not None else GAINS_FILE
    if not p.exists():
        if path is not None:
            raise ValueError(f"gains file {str(p)!r} not found")
        return p, {}
    with open(p) as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict):
        raise ValueError(f"gains file {str(p)!r} must map agent names to mappings of gains")
    return p, data


def _agent_gains(where: str, data: Mapping[Any, Any]) -> dict[str, dict[str, Any]]:
    if not all(isinstance(v, dict) or v is None for v in data.values()):
        raise ValueError(f"{where} must map agent names to mappings of gains")
    unknown = [k for k in data if not is_registered(str(k))]
    if unknown:
        raise ValueError(f"{where}: unknown agents {unknown}; valid agents: {agent_names()}")
    return {str(k): dict(v or {}) for k, v in data.items()}


def _gains_file(path: str | Path | None = None
               ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, dict[str, Any]]]]:
    """(per-agent gains, setting -> per-agent overrides) of the gains file, validated."""
    p, data = _read_gains_file(path)
    data = dict(data)
    raw_settings = data.pop(SETTINGS_KEY, None) or {}
    base = _agent_gains(f"gains file {str(p)!r}", data)
    if not isinstance(raw_settings, dict):
        raise ValueError(f"gains file {str(p)!r}: {SETTINGS_KEY!r} must map setting names to mappings of agents")
    settings: dict[str, dict[str, dict[str, Any]]] = {}
    for name, entries in raw_settings.items():
        if not isinstance(entries, dict) and entries is not None:
            raise ValueError(f"gains file {str(p)!r}: setting {name!r} must map agent names to mappings of gains")
        settings[str(name)] = _agent_gains(f"gains file {str(p)!r}, setting {name!r}", entries or {})
    return base, settings


def gain_settings(path: str | Path | None = None) -> list[str]:
    """The setting names under ``settings:`` of the gains file (default :data:`GAINS_FILE`)."""
    return sorted(_gains_file(path)[1])


def setting_gains(setting: str, path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """The per-agent overrides of one setting (``settings: <setting>:`` of the gains file); an
    unknown setting raises ValueError naming the valid ones."""
    settings = _gains_file(path)[1]
    if setting not in settings:
        raise ValueError(f"unknown gains setting {setting!r}; valid settings: {sorted(settings)} "
                         f"(under {SETTINGS_KEY!r} of {GAINS_FILE.name if path is None else path})")
    return settings[setting]


def load_gains(path: str | Path | None = None, setting: str | None = None) -> dict[str, dict[str, Any]]:
    """The gains file (default :data:`GAINS_FILE`): agent name -> mapping of gain overrides (empty if
    the default file is absent). The reserved key ``settings`` maps a setting name (e.g. ``auto``)
    to per-agent overrides; with ``setting`` they are merged over the per-agent gains (key by
    key). Unknown agents, or an unknown ``setting``, raise ValueError naming the valid ones."""
    base, _ = _gains_file(path)
    if setting is None:
        return base
    out = {k: dict(v) for k, v in base.items()}
    for agent, g in setting_gains(setting, path).items():
        out[agent] = {**out.get(agent, {}), **g}
    return out


def _gains(cls: type, name: str, overrides: Mapping[str, Any], file_gains: Mapping[str, Any]) -> Any:
    valid = [f.name for f in fields(cls)]
    merged = {**file_gains, **overrides}
    for key in merged:
        if key not in valid:
            raise ValueError(f"unknown gain {key!r} for agent {name!r}; valid keys: {valid}")
    base = cls()
    kw = {}
    for key, v in merged.items():
        default = getattr(base, key)
        if v is None:
            kw[key] = None
        elif isinstance(default, (int, float)) or default is None:
            try:
                kw[key] = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"gain {key!r} of agent {name!r} must be a number, got {v!r}") from None
        else:
            kw[key] = v
    return replace(base, **kw)


def classical_factory(cls: type) -> Factory:
    """The registry factory of a `Controller` subclass: its gains from the class defaults, then the
    gains file, then the overrides."""
    def factory(**overrides: Any) -> Controller:
        file_gains = load_gains().get(cls.name, {})
        return cls(_gains(cls.gains_class, cls.name, overrides, file_gains))

    factory.__doc__ = f"{cls.name}: gains {cls.gains_class.__name__} (defaults, then {GAINS_FILE.name}, then overrides)"
    return factory


def _fixed_factory(match: re.Match[str], **overrides: Any) -> Controller:
    name = match.group(0)
    if overrides:
        raise ValueError(f"{name}: the voltage is given by the name; unexpected gains {sorted(overrides)}")
    return FixedVoltage(FixedGains(voltage=float(match.group(1))), name=name)


CLASSICAL_AGENTS: tuple[str, ...] = ("passive", "skyhook_onoff", "skyhook_continuous", "groundhook", "hybrid",
                                     "add", "sh_add", "pid", "clipped_optimal")
for _cls in (Passive, SkyhookOnOff, SkyhookContinuous, Groundhook, Hybrid, ADD, SHADD, PID, AdaptivePID,
             ClippedOptimal):
    register_agent(_cls.name, classical_factory(_cls), description=_cls.description)
register_agent("fixed_<v>v", _fixed_factory, pattern=r"fixed_((?:\d+(?:\.\d*)?|\.\d+))v",
               description="constant voltage <v> V, e.g. fixed_0v, fixed_5v, fixed_2.5v")
def _fixed_max_factory(**overrides: Any) -> Controller:
    if overrides:
        raise ValueError(f"fixed_max: the voltage is the env's v_max; unexpected gains {sorted(overrides)}")
    return FixedVoltage(FixedGains(voltage=None), name="fixed_max")


register_agent("fixed_max", _fixed_max_factory,
               description="constant voltage at the env's v_max (5 V for the paper's models, 2.25 V for spencer)")


def _accepts_setting(factory: Factory) -> bool:
    import inspect

    try:
        return "setting" in inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False


def make_agent(name: str, *, setting: str | None = None, **overrides: Any) -> Any:
    """A fresh agent by name. Gains: the dataclass defaults, then the agent's entry in
    ``configs/agents/controllers.yaml`` (:data:`GAINS_FILE`), then, with ``setting`` (e.g.
    ``"auto"``), the entry of ``settings: <setting>: <name>:`` there, then ``overrides``. A factory
    that takes a ``setting`` keyword also receives it (the oracle row builds its skyhook start with
    it). Unknown names or settings raise ValueError listing the valid ones."""
    if not isinstance(name, str):
        raise ValueError(f"agent name must be a string, got {type(name).__name__}")
    factory: Factory | None = None
    match = None
    if name in _REGISTRY:
        factory = _REGISTRY[name][0]
    else:
        for pat, _, f, _ in _PATTERNS:
            match = pat.fullmatch(name)
            if match:
                factory = f
                break
    if factory is None:
        raise ValueError(f"unknown agent {name!r}; valid agents: {agent_names()}")
    if setting is not None:
        overrides = {**setting_gains(str(setting)).get(name, {}), **overrides}
        if _accepts_setting(factory):
            overrides["setting"] = str(setting)
    return factory(**overrides) if match is None else factory(match, **overrides)
