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


def _check_value(where: str, value: Any) -> None:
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
                        _check_value(f"road mixture {kind}.base.{bkey}", bval)
            elif key != "weight":
                _check_value(f"road mixture {kind}.{key}", value)
        out[kind] = dict(entry)
    if not total > 0:
        raise ValueError(f"road mixture: weights must sum to a positive number, got {total!r}")
    for kind, entry in out.items():
        _check_resolves(kind, entry)
    return out


def _uniform(lo: float, hi: float, rng: np.random.Generator) -> float:
    """``rng.uniform(lo, hi)``: the same value from the same draw (numpy computes
    lo + (hi - lo) u from one double u), without the cost of the array-capable call."""
    lo = float(lo)
    return lo + (float(hi) - lo) * rng.random()


def _draw(value: Any, rng: np.random.Generator) -> Any:
    if type(value) is dict or isinstance(value, Mapping):
        (dist, arg), = value.items()
        if dist == "uniform":
            return _uniform(arg[0], arg[1], rng)
        if dist == "log_uniform":
            return math.exp(_uniform(math.log(arg[0]), math.log(arg[1]), rng))
        choice = arg[int(rng.integers(len(arg)))]
        return choice.item() if isinstance(choice, np.generic) else choice
    return value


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


def sample_mixture(mixture: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """Draw one resolved road spec from the mixture."""
    kinds = list(mixture)
    cdf = _kind_cdf(tuple(float(mixture[k]["weight"]) for k in kinds))
    kind = kinds[bisect.bisect_right(cdf, rng.random())]  # = rng.choice(len(kinds), p=...)
    spec: dict[str, Any] = {"kind": kind}
    for key, value in mixture[kind].items():
        if key == "weight":
            continue
        if key == "base":
            if value is None:
                continue
            base = dict(value)
            p = float(base.pop("probability", 1.0))
            if rng.random() < p:  # = rng.uniform()
                spec["base"] = {"kind": "iso8608", **{k: _draw(v, rng) for k, v in base.items()}}
            continue
        spec[key] = _draw(value, rng)
    return resolve(spec, rng)
