"""Road specs: validation, named scenarios, resolution (drawing the road's seed) and packing
into the kernel's road row (``BUILDERS``: each kind's components).

A spec is a mapping with a ``kind`` (SI units throughout) or a scenario name:

| kind          | keys (defaults)                                                                  |
|---------------|----------------------------------------------------------------------------------|
| `sine`        | amplitude (0.075 m), frequency (2.1 Hz), phase (0 rad)                           |
| `step`        | height (0.075 m), t0 (1.0 s), rise_time (0.01 s)                                 |
| `white_noise` | amplitude (0.075 m, range [-A/2, A/2]), sample_time (0.02 s), seed               |
| `sine_noise`  | amplitude (0.075 m), frequency (20.8 Hz), phase (0), noise_std (0.0125 m), sample_time (0.02 s), seed |
| `iso8608`     | class (C), speed (20 m/s), method (filtered_noise), bound (mean), gd0 (None: from class, m^3), n_waves (100), seed |
| `bump`        | height (0.08 m), length (0.6 m), speed (10 m/s), position (10 m), base (None)    |
| `pothole`     | height (0.06 m, the depth), length (0.6 m), speed (10 m/s), position (10 m), base (None) |
| `speed_hump`  | height (0.08 m), length (3.7 m), speed (8 m/s), position (8 m), base (None)      |
| `flat`        | (none): r = 0                                                                    |

``base`` of an obstacle is an ``iso8608`` spec the obstacle sits on (its speed defaults to the
obstacle's; a resolved spec leaves ``base`` out when there is none). A resolved spec has every
other key filled in, including ``seed`` for random roads, so
``resolve(resolved)`` returns it unchanged and replays the identical road.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np

from .. import _rng
from . import iso8608
from .core import COMPONENT, ROAD_WIDTH
from .registry import SPEC_KINDS, component

#: spec kind -> its keys (besides ``kind``) with their defaults, in the order ``resolve`` fills
#: them in; the component registry's spec kinds (``registry.SPEC_KINDS``) after the built-in ones
DEFAULTS: dict[str, dict[str, Any]] = {
    "flat": {},
    "sine": {"amplitude": 0.075, "frequency": 2.1, "phase": 0.0},
    "step": {"height": 0.075, "t0": 1.0, "rise_time": 0.01},
    "white_noise": {"amplitude": 0.075, "sample_time": 0.02, "seed": None},
    "sine_noise": {"amplitude": 0.075, "frequency": 20.8, "phase": 0.0, "noise_std": 0.0125,
                   "sample_time": 0.02, "seed": None},
    "iso8608": {"class": "C", "speed": 20.0, "method": "filtered_noise", "bound": "mean", "gd0": None,
                "n_waves": 100, "seed": None},
    "bump": {"height": 0.08, "length": 0.6, "speed": 10.0, "position": 10.0, "base": None},
    "pothole": {"height": 0.06, "length": 0.6, "speed": 10.0, "position": 10.0, "base": None},
    "speed_hump": {"height": 0.08, "length": 3.7, "speed": 8.0, "position": 8.0, "base": None},
}
if set(SPEC_KINDS) & set(DEFAULTS):
    raise ValueError(f"road registry: spec kinds {sorted(set(SPEC_KINDS) & set(DEFAULTS))} exist already")
DEFAULTS.update({name: dict(d) for name, d in SPEC_KINDS.items()})
KINDS: tuple[str, ...] = tuple(DEFAULTS)
METHODS: tuple[str, ...] = ("sinusoids", "filtered_noise")
#: default vehicle speed of the ``iso_<class>`` scenarios [m/s] (72 km/h)
ISO_SCENARIO_SPEED = 20.0

SCENARIOS: dict[str, dict[str, Any]] = {
    "paper_noise": {"kind": "white_noise"},
    "paper_step": {"kind": "step"},
    "paper_sine_2.1": {"kind": "sine", "frequency": 2.1},
    "paper_sine_20.8": {"kind": "sine", "frequency": 20.8},
    "paper_sine_noise": {"kind": "sine_noise"},
    **{f"iso_{c}": {"kind": "iso8608", "class": c, "speed": ISO_SCENARIO_SPEED} for c in "ABCDEFGH"},
    "bump": {"kind": "bump"},
    "pothole": {"kind": "pothole"},
    "speed_hump": {"kind": "speed_hump"},
    "flat": {"kind": "flat"},
}

_POSITIVE = {"amplitude", "frequency", "height", "rise_time", "sample_time", "noise_std", "speed",
             "length", "gd0"}
_NONNEG = {"t0", "position"}


def _number(spec_kind: str, key: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"road {spec_kind!r}: {key} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"road {spec_kind!r}: {key} must be finite, got {value!r}")
    if key in _POSITIVE and not v > 0:
        raise ValueError(f"road {spec_kind!r}: {key} must be > 0, got {value!r}")
    if key in _NONNEG and v < 0:
        raise ValueError(f"road {spec_kind!r}: {key} must be >= 0, got {value!r}")
    return v


def _seed(kind: str, value: Any, rng: np.random.Generator | None) -> int:
    if value is None:
        if rng is None:
            rng = np.random.default_rng()
        return _rng.draw_key(rng)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < _rng.KEY_LIMIT:
        raise ValueError(f"road {kind!r}: seed must be an integer in [0, 2**53), got {value!r}")
    return int(value)


def resolve(spec: str | Mapping[str, Any], rng: np.random.Generator | None = None) -> dict[str, Any]:
    """Validate a spec or scenario name and fill in every default; draw missing seeds from ``rng``.

    Raises ValueError naming the bad field and the valid choices.
    """
    if isinstance(spec, str):
        if spec not in SCENARIOS:
            raise ValueError(f"unknown road scenario {spec!r}; valid scenarios: {list(SCENARIOS)}")
        spec = SCENARIOS[spec]
    if type(spec) is not dict and not isinstance(spec, Mapping):
        raise ValueError(f"a road must be a scenario name or a mapping with a 'kind', got {type(spec).__name__}")
    if "kind" not in spec:
        raise ValueError(f"a road spec needs a 'kind'; valid kinds: {list(KINDS)}")
    kind = spec["kind"]
    if kind not in DEFAULTS:
        raise ValueError(f"unknown road kind {kind!r}; valid kinds: {list(KINDS)}")
    defaults = DEFAULTS[kind]
    for key in spec:
        if key != "kind" and key not in defaults:
            raise ValueError(f"unknown key {key!r} for road {kind!r}; valid keys: {['kind'] + list(defaults)}")
    out: dict[str, Any] = {"kind": kind}
    for key, default in defaults.items():
        value = spec.get(key, default)
        if key == "seed":
            out[key] = _seed(kind, value, rng)
        elif key == "class":
            if value not in iso8608.CLASS_GD0:
                raise ValueError(f"road 'iso8608': unknown class {value!r}; valid classes: {list(iso8608.CLASS_GD0)}")
            out[key] = value
        elif key == "method":
            if value not in METHODS:
                raise ValueError(f"road 'iso8608': unknown method {value!r}; valid methods: {list(METHODS)}")
            out[key] = value
        elif key == "bound":
            if value not in iso8608.BOUND_FACTOR:
                raise ValueError(f"road 'iso8608': unknown bound {value!r}; valid bounds: {list(iso8608.BOUND_FACTOR)}")
            out[key] = value
        elif key == "n_waves":
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= int(value) <= 10000:
                raise ValueError(f"road 'iso8608': n_waves must be an integer in [1, 10000], got {value!r}")
            out[key] = int(value)
        elif key == "gd0":
            out[key] = None if value is None else _number(kind, key, value)
        elif key == "base":
            # an absent base is left out (not None), so that infos of several envs merge
            if value is not None:
                base = dict(value)
                if base.get("kind", "iso8608") != "iso8608":
                    raise ValueError(f"road {kind!r}: base must be an 'iso8608' spec, got kind {base.get('kind')!r}")
                base.setdefault("kind", "iso8608")
                base.setdefault("speed", out.get("speed", spec.get("speed", defaults["speed"])))
                out[key] = resolve(base, rng)
        else:
            out[key] = _number(kind, key, value)
    return out


def gd0(spec: Mapping[str, Any]) -> float:
    """G_d(n0) [m^3] of a resolved iso8608 spec."""
    if spec["gd0"] is not None:
        return float(spec["gd0"])
    return iso8608.CLASS_GD0[spec["class"]] * iso8608.BOUND_FACTOR[spec["bound"]]


# The components of each spec kind: kind -> builder of the kind's components ``[code, parameters...]``
# (``registry.component``) from its resolved spec. ``mixture_program`` traces these functions with
# stand-ins for drawn values, so a drawn value may only be passed on or multiplied by a number once.
Builder = Callable[[Mapping[str, Any]], list[list[float]]]


def _flat(spec: Mapping[str, Any]) -> list[list[float]]:
    return []


def _sine(spec: Mapping[str, Any]) -> list[list[float]]:
    return [component("sine", amplitude=spec["amplitude"], frequency=spec["frequency"], phase=spec["phase"])]


def _step(spec: Mapping[str, Any]) -> list[list[float]]:
    return [component("step", height=spec["height"], t0=spec["t0"], rise_time=spec["rise_time"])]


def _white_noise(spec: Mapping[str, Any]) -> list[list[float]]:
    return [component("uniform_noise", scale=spec["amplitude"], sample_time=spec["sample_time"], seed=spec["seed"])]


def _sine_noise(spec: Mapping[str, Any]) -> list[list[float]]:
    return [*_sine(spec),
            component("gauss_noise", scale=spec["noise_std"], sample_time=spec["sample_time"], seed=spec["seed"])]


def _iso8608(spec: Mapping[str, Any]) -> list[list[float]]:
    if spec["method"] == "sinusoids":
        return [component("iso_sinusoids", gd0=gd0(spec), speed=spec["speed"], n_waves=spec["n_waves"],
                          n_lo=iso8608.N_LO, n_hi=iso8608.N_HI, seed=spec["seed"])]
    return [component("iso_filtered", gd0=gd0(spec), speed=spec["speed"], n_cut=iso8608.N_CUT, seed=spec["seed"])]


def _obstacle(sign: float) -> Builder:
    """The builder of an obstacle kind: a haversine of ``sign * height`` (-1: a pothole), on its
    ``base`` road if it has one."""

    def build(spec: Mapping[str, Any]) -> list[list[float]]:
        comps = [component("haversine", height=sign * spec["height"], length=spec["length"], speed=spec["speed"],
                           position=spec["position"])]
        if spec.get("base") is not None:
            comps += components(spec["base"])
        return comps

    return build


def _registered(kind: str) -> Builder:
    """The builder of a spec kind that the component registry adds (``registry.SPEC_KINDS``):
    one component of that kind, its parameters from the spec's keys of the same names."""
    names = tuple(SPEC_KINDS[kind])

    def build(spec: Mapping[str, Any]) -> list[list[float]]:
        return [component(kind, **{p: spec[p] for p in names})]

    return build


#: spec kind -> the builder of its components from a resolved spec (``components``), in the
#: order of ``KINDS``
BUILDERS: dict[str, Builder] = {
    "flat": _flat,
    "sine": _sine,
    "step": _step,
    "white_noise": _white_noise,
    "sine_noise": _sine_noise,
    "iso8608": _iso8608,
    "bump": _obstacle(1.0),
    "pothole": _obstacle(-1.0),
    "speed_hump": _obstacle(1.0),
    **{kind: _registered(kind) for kind in SPEC_KINDS},
}
if tuple(BUILDERS) != KINDS:
    raise ValueError(f"road spec kinds: builders for {list(BUILDERS)}, defaults for {list(KINDS)}")


def components(spec: Mapping[str, Any]) -> list[list[float]]:
    """The road components ``[code, parameters...]`` of a resolved spec (``BUILDERS`` of its
    kind), at most two: what ``pack`` writes. ValueError naming the valid kinds for another kind."""
    kind = spec.get("kind")
    if kind not in BUILDERS:
        raise ValueError(f"unknown road kind {kind!r}; valid kinds: {list(KINDS)}")
    return BUILDERS[kind](spec)


def pack(spec: Mapping[str, Any]) -> np.ndarray:
    """The kernel's road row (``ROAD_WIDTH`` floats) of a resolved spec."""
    row = np.zeros(ROAD_WIDTH)
    for i, comp in enumerate(components(spec)):
        row[i * COMPONENT:i * COMPONENT + len(comp)] = comp
    return row
