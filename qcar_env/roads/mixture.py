"""Per-episode road randomisation: a mixture of road kinds with parameter ranges.

A mixture is a mapping ``kind -> {weight: w, <key>: value, ...}`` (``configs/env/default.yaml``
holds the default). Each value is a constant, ``{uniform: [lo, hi]}``, ``{log_uniform: [lo, hi]}``
or ``{choice: [a, b, ...]}``; an obstacle's ``base`` may carry ``probability`` (the chance that
the obstacle sits on that ISO road; default 1). Every draw goes through the generator passed in
(the env's seeded ``np_random``), and the result is a resolved spec with its own seed.
"""

from __future__ import annotations

import bisect
import functools
import math
from typing import Any, Mapping

import numpy as np

from .spec import KINDS, resolve

_DISTRIBUTIONS = ("uniform", "log_uniform", "choice")


def check_value(where: str, value: Any) -> None:
    """Raise ValueError (prefixed with ``where``) unless ``value`` is a constant or one of the
    random values ``{uniform: [lo, hi]}``, ``{log_uniform: [lo, hi]}``, ``{choice: [...]}``: an
    entry of a road mixture or of ``EnvConfig.randomize``."""
    if isinstance(value, Mapping):
        if len(value) != 1 or next(iter(value)) not in _DISTRIBUTIONS:
            raise ValueError(f"{where}: a random value is one of {{uniform: [lo, hi]}}, {{log_uniform: [lo, hi]}}, "
                             f"{{choice: [...]}}; got {dict(value)!r}")
        (dist, arg), = value.items()
        if dist in ("uniform", "log_uniform"):
            if not (isinstance(arg, (list, tuple)) and len(arg) == 2 and all(isinstance(a, (int, float)) for a in arg)
                    and arg[0] <= arg[1]):
                raise ValueError(f"{where}: {dist} needs [lo, hi] with lo <= hi, got {arg!r}")
            if dist == "log_uniform" and not arg[0] > 0:
                raise ValueError(f"{where}: log_uniform needs lo > 0, got {arg!r}")
        elif not (isinstance(arg, (list, tuple)) and len(arg) > 0):
            raise ValueError(f"{where}: choice needs a non-empty list, got {arg!r}")


def _candidates(value: Any) -> list[Any]:
    """Every extreme a random value can take: both ends of a range, every choice."""
    if isinstance(value, Mapping):
        (dist, arg), = value.items()
        return list(arg)
    return [value]


def _check_resolves(kind: str, entry: Mapping[str, Any]) -> None:
    """Resolve the kind with every key at each of its extremes (so no typo or bad bound waits
    for an unlucky draw to surface)."""
    keys = {k: _candidates(v) for k, v in entry.items() if k not in ("weight", "base")}
    base = entry.get("base")
    base_keys = {}
    if isinstance(base, Mapping):
        p = base.get("probability", 1.0)
        if not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
            raise ValueError(f"road mixture {kind}.base.probability must be in [0, 1], got {p!r}")
        base_keys = {k: _candidates(v) for k, v in base.items() if k != "probability"}
    first = {k: c[0] for k, c in keys.items()}
    first_base = {k: c[0] for k, c in base_keys.items()}
    variants = [(first, first_base)]
    variants += [({**first, k: c}, first_base) for k, cs in keys.items() for c in cs[1:]]
    variants += [(first, {**first_base, k: c}) for k, cs in base_keys.items() for c in cs[1:]]
    for spec, bspec in variants:
        full = {"kind": kind, **spec}
        if isinstance(base, Mapping):
            full["base"] = {"kind": "iso8608", **bspec}
        resolve(full, np.random.default_rng(0))


def validate_mixture(mixture: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Check a mixture: kinds, weights, value forms, and that every kind resolves at the
    extremes of all its ranges and choices."""
    if not isinstance(mixture, Mapping) or not mixture:
        raise ValueError("road mixture must be a non-empty mapping of kind -> {weight, ...}")
    out: dict[str, dict[str, Any]] = {}
    total = 0.0
    for kind, entry in mixture.items():
        if kind not in KINDS:
            raise ValueError(f"road mixture: unknown kind {kind!r}; valid kinds: {list(KINDS)}")
        if not isinstance(entry, Mapping) or "weight" not in entry:
            raise ValueError(f"road mixture: entry {kind!r} needs a 'weight'")
        w = entry["weight"]
        if not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
            raise ValueError(f"road mixture: weight of {kind!r} must be a finite number >= 0, got {w!r}")
        total += w
        for key, value in entry.items():
            if key == "base" and isinstance(value, Mapping):
                for bkey, bval in value.items():
                    if bkey != "probability":
                        check_value(f"road mixture {kind}.base.{bkey}", bval)
            elif key != "weight":
                check_value(f"road mixture {kind}.{key}", value)
        out[kind] = dict(entry)
    if not total > 0:
        raise ValueError(f"road mixture: weights must sum to a positive number, got {total!r}")
    for kind, entry in out.items():
        _check_resolves(kind, entry)
    return out


def draw_value(value: Any, rng: np.random.Generator) -> Any:
    """One value of a mixture or randomisation entry (a constant or a distribution, as
    ``check_value`` admits) drawn through ``rng``."""
    return _draw_planned(_plan_value(value), rng)


#: the first item of a value's plan (``MixtureSampler.plans``), which says what follows it:
#: (PLAN_CONST, value), (PLAN_UNIFORM, lo, hi - lo), (PLAN_LOG_UNIFORM, ln lo, ln hi - ln lo) or
#: (PLAN_CHOICE, options), with the floats that the draw combines computed once
PLAN_CONST, PLAN_UNIFORM, PLAN_LOG_UNIFORM, PLAN_CHOICE = range(4)


def _plan_value(value: Any) -> tuple:
    if type(value) is dict or isinstance(value, Mapping):
        (dist, arg), = value.items()
        if dist == "uniform":
            lo = float(arg[0])
            return PLAN_UNIFORM, lo, float(arg[1]) - lo
        if dist == "log_uniform":
            lo = math.log(arg[0])
            return PLAN_LOG_UNIFORM, lo, math.log(arg[1]) - lo
        return PLAN_CHOICE, tuple(a.item() if isinstance(a, np.generic) else a for a in arg)
    return PLAN_CONST, value


def _draw_planned(plan: tuple, rng: np.random.Generator) -> Any:
    """A value from its plan. ``uniform`` is lo + (hi - lo) u of one double u: the value and
    generator state of ``rng.uniform(lo, hi)`` (numpy forms it so) without the cost of that
    array-capable call; ``log_uniform`` the exp of such a draw of the log; ``choice`` the option
    at ``rng.integers(n)``."""
    op = plan[0]
    if op == PLAN_UNIFORM:
        return plan[1] + plan[2] * rng.random()
    if op == PLAN_LOG_UNIFORM:
        return math.exp(plan[1] + plan[2] * rng.random())
    if op == PLAN_CHOICE:
        options = plan[1]
        return options[int(rng.integers(len(options)))]
    return plan[1]


@functools.lru_cache(maxsize=64)
def _kind_cdf(weights: tuple[float, ...]) -> tuple[float, ...]:
    """The cumulative distribution ``Generator.choice(n, p=w / w.sum())`` searches, computed as
    it computes it (so that a draw below picks the same kind from the same generator state)."""
    w = np.array(weights)
    if not w.sum() > 0:
        raise ValueError(f"road mixture: weights must sum to a positive number, got {w.sum()!r}")
    cdf = (w / w.sum()).cumsum()
    cdf /= cdf[-1]
    return tuple(cdf.tolist())


class MixtureSampler:
    """A road mixture made ready for drawing: ``sampler(rng)`` draws one resolved road spec,
    as ``sample_mixture`` describes. Built once per env configuration
    (``EnvConfig.road_sampler``), so that a reset does not walk the mixture's mappings.

    Attributes:
        cdf: the kinds' cumulative weights, as ``Generator.choice`` computes them.
        plans: per kind, ``(kind, keys, base)``: ``keys`` the entry's ``(key, plan)`` in order
            (plans as ``PLAN_CONST`` describes; None at the base's place), ``base`` None or
            ``(probability, ((key, plan), ...))``. ``roads.MixtureProgram`` compiles them.
    """

    __slots__ = ("cdf", "plans")

    def __init__(self, mixture: Mapping[str, Mapping[str, Any]]) -> None:
        self.cdf = _kind_cdf(tuple(float(entry["weight"]) for entry in mixture.values()))
        plans = []
        for kind in mixture:
            keys, base = [], None
            for key, value in mixture[kind].items():
                if key == "weight":
                    continue
                if key == "base":
                    if value is not None:
                        entry = dict(value)
                        p = float(entry.pop("probability", 1.0))
                        base = (p, tuple((k, _plan_value(v)) for k, v in entry.items()))
                        keys.append((key, None))  # the base's place among the keys
                    continue
                keys.append((key, _plan_value(value)))
            plans.append((kind, tuple(keys), base))
        self.plans = tuple(plans)

    def __call__(self, rng: np.random.Generator) -> dict[str, Any]:
        kind, keys, base = self.plans[bisect.bisect_right(self.cdf, rng.random())]  # = rng.choice(n, p=...)
        spec: dict[str, Any] = {"kind": kind}
        for key, plan in keys:
            if plan is None:
                if rng.random() < base[0]:  # = rng.uniform()
                    spec["base"] = {"kind": "iso8608", **{k: _draw_planned(v, rng) for k, v in base[1]}}
            else:
                spec[key] = _draw_planned(plan, rng)
        return resolve(spec, rng)


def sample_mixture(mixture: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """Draw one resolved road spec from the mixture: the kind as ``rng.choice(n, p=weights /
    sum)``, then each key in the entry's order (``uniform`` as ``rng.uniform(lo, hi)``,
    ``log_uniform`` as ``exp(rng.uniform(ln lo, ln hi))``, ``choice`` as the option at
    ``rng.integers(n)``; an obstacle's ``base`` when ``rng.uniform() < probability``), then the
    seeds (``spec.resolve``)."""
    return MixtureSampler(mixture)(rng)
