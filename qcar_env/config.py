"""Environment configuration: one frozen dataclass, loadable from YAML.

``EnvConfig.from_dict`` takes exactly the keyword arguments of ``QuarterCarMR-v0`` (the same
keys as ``configs/env/default.yaml``); unknown keys raise ValueError naming the valid ones.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from . import roads
from .checks import FLAG, NON_NEGATIVE, POSITIVE, Bound, check_fields, check_keys, check_params, check_scales, \
    damper_bounds, value_of
from .dampers import DAMPERS, DamperParams, make_damper
from .kernel import SIGNALS, WK_SIGNALS
from .params import VEHICLE_BOUNDS, VehicleParams, make_vehicle
from .preview import preview_name, preview_steps
from .roads.mixture import check_value

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"

#: signals an observation may contain, with units and finite bounds (saturating sensors)
OBSERVABLE: dict[str, tuple[str, float, float, str]] = {
    "z_s": ("m", -5.0, 5.0, "body (sprung-mass) displacement about static equilibrium"),
    "dz_s": ("m/s", -50.0, 50.0, "body velocity"),
    "z_u": ("m", -5.0, 5.0, "wheel (unsprung-mass) displacement"),
    "dz_u": ("m/s", -50.0, 50.0, "wheel velocity"),
    "ddz_s": ("m/s^2", -5000.0, 5000.0, "body acceleration"),
    "ddz_u": ("m/s^2", -50000.0, 50000.0, "wheel acceleration"),
    "travel": ("m", -5.0, 5.0, "suspension travel z_s - z_u"),
    "dtravel": ("m/s", -50.0, 50.0, "suspension travel rate"),
    "voltage": ("V", 0.0, math.inf, "applied damper voltage (after the current-driver lag); bound v_max"),
    "road": ("m", -5.0, 5.0, "road height under the tyre"),
    "droad": ("m/s", -50.0, 50.0, "road vertical velocity"),
    "force": ("N", -1e6, 1e6, "MR damper force (load cell)"),
    "tyre_force": ("N", -1e7, 1e7, "dynamic tyre force k_u (r - z_u) + c_u (r' - z_u')"),
    "contact_force": ("N", -1e7, 1e7, "total tyre contact force (static load + dynamic)"),
    "damper_state_0": ("model", -1e3, 1e3, "first internal damper state (w, y)"),
    "damper_state_1": ("model", -1e3, 1e3, "second internal damper state (Spencer's z)"),
    "a_w": ("m/s^2", -5000.0, 5000.0, "ISO 2631-1 W_k-weighted body acceleration"),
}
DEFAULT_OBSERVATION: tuple[str, ...] = ("z_s", "dz_s", "z_u", "dz_u", "ddz_s", "travel", "dtravel", "voltage")
WIRINGS: tuple[str, ...] = ("relative", "sprung")
#: the info key that is no kernel signal: whether the tyre has left the road (contact force <= 0)
LIFT_OFF = "tyre_lift_off"
#: the per-step info keys an env can report: every kernel signal, then tyre_lift_off
INFO_SIGNALS: tuple[str, ...] = (*SIGNALS, LIFT_OFF)
#: the signals that the kernel integrates over the sub-steps (the energy balance, in J): computed
#: only for envs that report one of them (``batch.lean``)
ENERGY_SIGNALS: tuple[str, ...] = ("e_road", "e_visc", "e_mr")
#: the step info's default keys (in the order of INFO_SIGNALS): the motion, the road, the voltage
#: and the MR force, with the three classic criteria (ride comfort ``ddz_s``, working space
#: z_s - z_u, road holding ``tyre_force``). What follows from these is left out, since every key
#: costs the single env's step a dict entry (docs/performance.md); ``info_keys="all"`` has them all
DEFAULT_INFO_KEYS: tuple[str, ...] = tuple(k for k in INFO_SIGNALS if k in {
    "t", "z_s", "dz_s", "z_u", "dz_u", "ddz_s", "road", "force", "tyre_force", "voltage"})
#: the ``info_keys`` value of the default keys (``EnvConfig``'s default): DEFAULT_INFO_KEYS, then
#: ``tyre_lift_off`` for a vehicle with tyre lift-off (the flag is part of the step info's API)
DEFAULT = "default"


def default_info_keys(lift_off: bool) -> tuple[str, ...]:
    """The default step-info keys of a vehicle with (``lift_off``) or without tyre lift-off."""
    return (*DEFAULT_INFO_KEYS, LIFT_OFF) if lift_off else DEFAULT_INFO_KEYS


def every_info_key(keys: Any) -> bool:
    """Whether an ``info_keys`` value asks for every key: None, ``"all"`` or ``["all"]`` (which
    ``EnvConfig`` stores as None)."""
    if keys is None or (isinstance(keys, str) and keys == "all"):
        return True
    return isinstance(keys, (list, tuple)) and len(keys) == 1 and isinstance(keys[0], str) and keys[0] == "all"


def canonical_info_keys(keys: Iterable[str] | str | None, lift_off: bool = False) -> tuple[str, ...]:
    """The step-info keys that an ``info_keys`` value names, in the order every env reports them,
    that of ``INFO_SIGNALS`` (the kernel signals, then ``tyre_lift_off``): all of them for
    ``every_info_key``; ``"default"`` the default keys (``default_info_keys(lift_off)``); a
    single name; or the names of a list or other iterable. The one check of the value:
    ValueError for another type, for a name that is not an info key (naming the valid ones) and
    for a name given twice."""
    if every_info_key(keys):
        return INFO_SIGNALS
    if isinstance(keys, str) and keys == DEFAULT:
        return default_info_keys(lift_off)
    if isinstance(keys, str):
        keys = (keys,)
    elif isinstance(keys, (bytes, Mapping)) or not isinstance(keys, Iterable):
        raise ValueError(f"info_keys must be a list of names, 'default', 'all' or None (all), got {keys!r}")
    keys = tuple(keys)
    for name in keys:
        if name not in INFO_SIGNALS:
            raise ValueError(f"unknown info key {name!r}; valid: {list(INFO_SIGNALS)}")
    for name in keys:
        if keys.count(name) > 1:
            raise ValueError(f"info_keys names {name!r} twice: {list(keys)}")
    return tuple(k for k in INFO_SIGNALS if k in keys)


def info_signals(keys: Iterable[str] | str | None) -> tuple[tuple[str, ...], bool]:
    """(the kernel signals among the info keys of ``keys`` (``canonical_info_keys``), in order;
    whether they include ``tyre_lift_off``, which an info reports after the signals)."""
    keys = canonical_info_keys(keys)
    return tuple(k for k in keys if k != LIFT_OFF), LIFT_OFF in keys


@dataclass(frozen=True)
class RewardWeights:
    """r = -(w_z (z_s/z_ref)^2 + w_a (z_s''/a_ref)^2 + w_aw (a_w/a_ref)^2 + w_tyre (ρ/tyre_ref)^2)
    - w_travel ((|travel| - travel_limit)^+/travel_limit)^2 - w_voltage (v/v_max)^2, with the squares
    averaged over the control step's sub-steps; a_w is the ISO 2631-1 W_k-weighted body
    acceleration and ρ = F_t / ((m_s + m_u) g) the dynamic tyre load ratio."""

    w_z: float = 1.0
    z_ref: float = 0.02
    w_a: float = 1.0
    a_ref: float = 1.0
    w_travel: float = 0.0
    travel_limit: float = 0.1
    w_voltage: float = 0.0
    w_aw: float = 0.0
    w_tyre: float = 0.0
    tyre_ref: float = 0.1

    def __post_init__(self) -> None:
        check_params("reward", self, REWARD_BOUNDS)


#: each weight >= 0, each reference scale > 0 (``checks.value_of``)
REWARD_BOUNDS: dict[str, Bound] = {f.name: POSITIVE if f.name in ("z_ref", "a_ref", "travel_limit", "tyre_ref")
                                   else NON_NEGATIVE for f in fields(RewardWeights)}


def _load_default_mixture() -> dict[str, Any]:
    with open(CONFIG_DIR / "env" / "default.yaml") as fh:
        return yaml.safe_load(fh)["road_mixture"]


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a QuarterCarMR env (see the env's docstring for the table)."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    damper: DamperParams = field(default_factory=lambda: make_damper("bouc_wen"))
    damper_input: str = "relative"
    road: Any = None
    road_mixture: Mapping[str, Any] = field(default_factory=_load_default_mixture)
    v_max: float | None = None
    voltage_lag: float | None = None
    control_dt: float = 0.01
    sim_dt: float = 0.001
    episode_seconds: float = 10.0
    normalized_action: bool = False
    observation: tuple[str, ...] = DEFAULT_OBSERVATION
    obs_noise: Mapping[str, float] = field(default_factory=dict)
    reward: RewardWeights = field(default_factory=RewardWeights)
    randomize: Mapping[str, Any] = field(default_factory=dict)
    info_keys: tuple[str, ...] | str | None = DEFAULT
    preview: tuple[float, ...] = ()
    preview_noise: float = 0.0

    def __post_init__(self) -> None:
        # objects here (``from_dict`` takes names and mappings); their values are checked below
        if not isinstance(self.vehicle, VehicleParams):
            raise ValueError(f"vehicle must be VehicleParams (EnvConfig.from_dict takes a preset name or a mapping), "
                             f"got {self.vehicle!r}")
        if not isinstance(self.damper, tuple(DAMPERS.values())):
            raise ValueError(f"damper must be damper parameters (EnvConfig.from_dict takes a name or a mapping), "
                             f"got {self.damper!r}")
        check_params("damper", self.damper, damper_bounds(self.damper))
        if self.damper_input not in WIRINGS:
            raise ValueError(f"unknown damper_input {self.damper_input!r}; valid: {list(WIRINGS)}")
        for name in ("control_dt", "sim_dt", "episode_seconds"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        ratio = self.control_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"control_dt ({self.control_dt}) must be a whole multiple of sim_dt ({self.sim_dt})")
        if self.v_max is not None and not (math.isfinite(self.v_max) and self.v_max > 0):
            raise ValueError(f"v_max must be a finite number > 0, got {self.v_max!r}")
        if self.voltage_lag is not None and not (math.isfinite(self.voltage_lag) and self.voltage_lag > 0):
            raise ValueError(f"voltage_lag must be None or a finite rate > 0 [1/s], got {self.voltage_lag!r}")
        if not self.observation or len(self.observation) > 32:
            raise ValueError("observation must name between 1 and 32 signals")
        for name in self.observation:
            if name not in OBSERVABLE:
                raise ValueError(f"unknown observation signal {name!r}; valid signals: {list(OBSERVABLE)}")
        if len(set(self.observation)) != len(self.observation):
            raise ValueError(f"observation names a signal twice: {list(self.observation)}")
        if isinstance(self.preview, (str, bytes)) or not isinstance(self.preview, (list, tuple)):
            raise ValueError(f"preview must be a list of look-ahead times [s], got {self.preview!r}")
        try:
            object.__setattr__(self, "preview", tuple(float(t) for t in self.preview))
        except (TypeError, ValueError):
            raise ValueError(f"preview must be a list of look-ahead times [s], got {self.preview!r}") from None
        preview_steps(self.preview, self.control_dt)
        if not (isinstance(self.preview_noise, (int, float)) and math.isfinite(self.preview_noise)
                and self.preview_noise >= 0):
            raise ValueError(f"preview_noise must be a finite sd >= 0 [m], got {self.preview_noise!r}")
        if self.preview_noise > 0 and not self.preview:
            raise ValueError("preview_noise is set but preview names no look-ahead times")
        for name, std in self.obs_noise.items():
            if name not in self.observation:
                raise ValueError(f"obs_noise names {name!r}, which is not in the observation {list(self.observation)}")
            value_of(f"obs_noise.{name}", std, NON_NEGATIVE)  # a std
        # in the order the envs report them; None for every key; "default" stored as its keys
        keys = canonical_info_keys(self.info_keys, self.vehicle.tyre_lift_off)
        object.__setattr__(self, "info_keys", None if every_info_key(self.info_keys) else keys)
        if self.road is not None:
            roads.resolve(self.road, None)
        roads.validate_mixture(self.road_mixture)
        if self.weighted and self.sim_dt > 0.02:
            raise ValueError(f"sim_dt={self.sim_dt:g} s is too long for the W_k filter that this config runs "
                             "(reward.w_aw, reward.w_tyre or a W_k signal): need sim_dt <= 0.02 s")
        # the mixture made ready for drawing, once (``road_sampler``)
        object.__setattr__(self, "_road_sampler", roads.MixtureSampler(self.road_mixture))
        if not isinstance(self.randomize, Mapping):
            raise ValueError(f"randomize must be a mapping {{group: {{parameter: scale factor}}}}, got "
                             f"{self.randomize!r}")
        for group, entries in self.randomize.items():
            if group not in ("vehicle", "damper"):
                raise ValueError(f"randomize: unknown group {group!r}; valid groups: ['vehicle', 'damper']")
            target = self.vehicle if group == "vehicle" else self.damper
            if not isinstance(entries, Mapping):
                raise ValueError(f"randomize.{group} must be a mapping {{parameter: scale factor}}, got {entries!r}")
            # the parameters that hold a number (not None, not a flag) scale
            valid = [f.name for f in fields(target) if isinstance(getattr(target, f.name), float)]
            check_keys(f"randomize.{group}", entries, valid)
            for key, value in entries.items():
                check_value(f"randomize.{group}.{key}", value)
            bounds = VEHICLE_BOUNDS if group == "vehicle" else damper_bounds(target)
            check_scales(f"randomize.{group}", target, entries, bounds)

    @property
    def weighted(self) -> bool:
        """Whether the kernel runs the ISO 2631-1 W_k filter of the body acceleration for this
        config: its reward weighs a_w or the tyre load (``w_aw``, ``w_tyre``), or its observation
        or step info names a W_k signal (``a_w``, ``a_w_rms``, ``tyre_load_rms``). An info of every
        signal (``info_keys="all"``) alone does not run it (its W_k signals are then 0): the filter
        costs a plant evaluation per sub-step and a compiled form of the integrator of its own."""
        if self.reward.w_aw > 0 or self.reward.w_tyre > 0:
            return True
        keys = () if self.info_keys is None else self.info_keys  # ("all" alone does not run it)
        return any(k in WK_SIGNALS for k in (*self.observation, *keys))

    @property
    def obs_names(self) -> tuple[str, ...]:
        """The observation's columns: the ``observation`` signals, then the road preview points
        (``preview.preview_name``: ``road_ahead_<tau>``)."""
        return (*self.observation, *(preview_name(t) for t in self.preview))

    @property
    def road_sampler(self) -> "roads.MixtureSampler":
        """``road_mixture`` made ready for drawing, as it was when the config was made:
        ``road_sampler(rng)`` equals ``roads.sample_mixture(road_mixture, rng)``."""
        return self._road_sampler

    @property
    def n_substeps(self) -> int:
        return int(round(self.control_dt / self.sim_dt))

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_seconds / self.control_dt))

    @property
    def voltage_max(self) -> float:
        """v_max, or the damper's rated maximum when v_max is None."""
        return float(self.v_max) if self.v_max is not None else float(self.damper.v_max)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None = None, **overrides: Any) -> "EnvConfig":
        """Build from env keyword arguments / YAML keys; ``config=`` names a YAML file whose keys
        are overridden by the other arguments."""
        merged: dict[str, Any] = {}
        data = dict(data or {})
        data.update(overrides)
        path = data.pop("config", None)
        if path is not None:
            merged.update(load_config(path))
        merged.update(data)
        valid = [f.name for f in fields(cls)]
        for key in merged:
            if key not in valid:
                raise ValueError(f"unknown env argument {key!r}; valid arguments: {valid + ['config']}")
        kw: dict[str, Any] = {}
        if "vehicle" in merged:
            kw["vehicle"] = make_vehicle(merged["vehicle"])
        if "damper" in merged:
            kw["damper"] = make_damper(merged["damper"])
        if "reward" in merged:
            r = merged["reward"]
            if not isinstance(r, RewardWeights):
                r = RewardWeights(**check_fields("reward", r, REWARD_BOUNDS))
            kw["reward"] = r
        if "observation" in merged:
            obs = merged["observation"]
            kw["observation"] = (obs,) if isinstance(obs, str) else tuple(obs)
        if "info_keys" in merged:
            kw["info_keys"] = merged["info_keys"]
        for key in ("obs_noise", "randomize", "road_mixture"):
            if key in merged:
                if not isinstance(merged[key] or {}, Mapping):
                    raise ValueError(f"{key} must be a mapping, got {merged[key]!r}")
                kw[key] = dict(merged[key] or {})
        for key in ("damper_input", "road"):
            if key in merged:
                kw[key] = merged[key]
        for key in ("v_max", "voltage_lag"):
            if key in merged:
                kw[key] = value_of(key, merged[key], Bound(0.0, strict=True, none=True))
        for key in ("control_dt", "sim_dt", "episode_seconds"):
            if key in merged:
                kw[key] = value_of(key, merged[key], POSITIVE)
        if "normalized_action" in merged:
            kw["normalized_action"] = value_of("normalized_action", merged["normalized_action"], FLAG)
        if "preview" in merged:
            pv = merged["preview"]
            kw["preview"] = () if pv is None else (tuple(pv) if isinstance(pv, (list, tuple)) else pv)
        if "preview_noise" in merged:
            kw["preview_noise"] = merged["preview_noise"]
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (YAML/JSON friendly)."""
        d = asdict(self)
        d["damper"] = {"model": self.damper.name, **asdict(self.damper)}
        d["observation"] = list(self.observation)
        d["info_keys"] = None if self.info_keys is None else list(self.info_keys)
        d["preview"] = list(self.preview)
        return d


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML config; a bare name is looked up in ``configs/env/``."""
    p = Path(path)
    if not p.exists() and not p.suffix:
        p = CONFIG_DIR / "env" / f"{path}.yaml"
    if not p.exists():
        raise ValueError(f"config file {str(path)!r} not found")
    with open(p) as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict):
        raise ValueError(f"config file {str(p)!r} must hold a mapping")
    return data


def load_config(path: str | Path, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """An env config file's arguments, with its own ``config:`` key (a base file) expanded: the
    base's keys, overridden by the file's (``auto_preview`` extends ``auto``)."""
    data = load_yaml(path)
    name = str(path)
    if name in _seen:
        raise ValueError(f"config file {name!r} includes itself through 'config': {list(_seen) + [name]}")
    base = data.pop("config", None)
    if base is None:
        return data
    merged = load_config(base, (*_seen, name))
    merged.update(data)
    return merged


__all__ = ["EnvConfig", "load_config", "RewardWeights", "REWARD_BOUNDS", "OBSERVABLE", "DEFAULT_OBSERVATION", "WIRINGS",
           "INFO_SIGNALS", "LIFT_OFF", "ENERGY_SIGNALS", "DEFAULT_INFO_KEYS", "DEFAULT", "default_info_keys",
           "canonical_info_keys", "every_info_key", "info_signals", "load_yaml", "replace"]
