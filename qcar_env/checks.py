"""The one check of a config's parameter values: the vehicle, damper, reward and randomize groups.

Every bad value raises ValueError naming its full path (``vehicle.m_s``, ``damper.c0``,
``reward.w_a``, ``randomize.vehicle.m_s``): a value of the wrong type, a non-finite one, one
outside its ``Bound`` and, listing the valid keys, an unknown key.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace
from numbers import Real
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["Bound", "ANY", "NON_NEGATIVE", "POSITIVE", "FLAG", "DAMPER_BOUNDS", "RANDOMIZE_CORNERS", "value_of",
           "check_keys", "check_fields", "check_params", "damper_bounds", "check_scales"]


@dataclass(frozen=True)
class Bound:
    """A parameter's valid values: a finite real number >= ``lo`` (> ``lo`` with ``strict``),
    and also +inf with ``inf``, None with ``none``."""

    lo: float = -math.inf
    strict: bool = False
    inf: bool = False
    none: bool = False

    def admits(self, v: float) -> bool:
        if v == math.inf and self.inf:
            return True
        return math.isfinite(v) and (v > self.lo if self.strict else v >= self.lo)

    def describe(self) -> str:
        text = "a finite number"
        if self.lo > -math.inf:
            text += f" {'>' if self.strict else '>='} {self.lo:g}"
        return text + " or inf" * self.inf + " or None" * self.none


ANY = Bound()
NON_NEGATIVE = Bound(0.0)
POSITIVE = Bound(0.0, strict=True)
#: a bool field (``VehicleParams.tyre_lift_off``)
FLAG = "bool"

#: damper model -> its parameters' bounds (the physical signs; ``identify.fitting.DEFAULT_BOUNDS``
#: are fitting ranges within them). A model's fields missing here must only be finite. (Kept
#: outside ``dampers/``: every file there is a source of the compiled kernels, ``_cache.INLINED``.)
DAMPER_BOUNDS: dict[str, dict[str, Bound]] = {
    "passive": {},
    "bingham": {"c0": NON_NEGATIVE, "f0": ANY, "fc_a": NON_NEGATIVE, "fc_b": NON_NEGATIVE, "v_eps": POSITIVE},
    "dahl": {"k": NON_NEGATIVE, "k_wa": NON_NEGATIVE, "k_wb": NON_NEGATIVE, "rho": POSITIVE},
    "lugre": {"f_c": POSITIVE, "f_s": POSITIVE, "v_s": POSITIVE, "sigma0": POSITIVE, "sigma_a": NON_NEGATIVE,
              "sigma_b": NON_NEGATIVE, "sigma1": NON_NEGATIVE, "sigma2_a": NON_NEGATIVE, "sigma2_b": NON_NEGATIVE},
    "bouc_wen": {"gamma": NON_NEGATIVE, "beta": ANY, "a": NON_NEGATIVE, "n": Bound(1.0), "k0": ANY,
                 "c0a": NON_NEGATIVE, "c0b": NON_NEGATIVE, "alpha_a": NON_NEGATIVE, "alpha_b": NON_NEGATIVE, "f0": ANY},
    "spencer": {"alpha_a": NON_NEGATIVE, "alpha_b": NON_NEGATIVE, "c0a": POSITIVE, "c0b": NON_NEGATIVE,
                "k0": NON_NEGATIVE, "c1a": POSITIVE, "c1b": NON_NEGATIVE, "k1": NON_NEGATIVE, "gamma": POSITIVE,
                "beta": POSITIVE, "a": POSITIVE, "n": Bound(1.0)},
    "variable": {"c_min": NON_NEGATIVE, "c_max": NON_NEGATIVE},
}

#: ``check_scales`` tries every combination of the randomised parameters' extremes when there
#: are at most this many (each parameter's own extremes are always checked)
RANDOMIZE_CORNERS = 4096


def value_of(path: str, value: Any, bound: Bound | str = ANY) -> Any:
    """``value`` as a float (a bool for ``FLAG``; None where ``bound.none``), or ValueError naming
    ``path``: a value that is not a real number (a bool or a str is not one), not finite, or
    outside ``bound``."""
    if bound == FLAG:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise ValueError(f"{path} must be true or false, got {value!r}")
    if value is None and bound.none:
        return None
    if isinstance(value, Real) and not isinstance(value, (bool, np.bool_)):
        v = float(value)
        if bound.admits(v):
            return v
    hint = ""
    if isinstance(value, str):
        try:
            float(value)
            hint = " (YAML reads 1e3 as a string: write 1.0e3)"
        except ValueError:
            pass
    raise ValueError(f"{path} must be {bound.describe()}, got {value!r}{hint}")


def check_keys(path: str, data: Mapping[str, Any], valid: Sequence[str]) -> None:
    """ValueError naming ``path.key`` and the valid keys for a key of ``data`` not in ``valid``."""
    for key in data:
        if key not in valid:
            raise ValueError(f"unknown key {path}.{key}; valid keys: {list(valid)}")


def check_fields(path: str, data: Mapping[str, Any], bounds: Mapping[str, Bound | str],
                 extra: Sequence[str] = ()) -> dict[str, Any]:
    """The values of a mapping of parameters (``extra`` keys, such as ``preset``, left out),
    each checked (``value_of``) against its bound; unknown keys raise (``check_keys``)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{path} must be a mapping of parameters, got {data!r}")
    check_keys(path, data, [*extra, *bounds])
    return {k: value_of(f"{path}.{k}", v, bounds[k]) for k, v in data.items() if k not in extra}


def check_params(path: str, params: Any, bounds: Mapping[str, Bound | str]) -> None:
    """Check every field of a parameter dataclass (``value_of``; a field without a bound: any
    finite number)."""
    for f in fields(params):
        value_of(f"{path}.{f.name}", getattr(params, f.name), bounds.get(f.name, ANY))


def damper_bounds(params: Any) -> dict[str, Bound]:
    """The bounds of a damper parameter object's fields (``DAMPER_BOUNDS``; others: finite)."""
    table = DAMPER_BOUNDS.get(params.name, {})
    return {f.name: table.get(f.name, ANY) for f in fields(params)}


def _extremes(value: Any) -> list[Any]:
    """The values whose range a randomisation entry spans: a constant, both ends of a
    ``uniform`` or ``log_uniform`` range, every ``choice`` (``roads.mixture.check_value``'s forms)."""
    if isinstance(value, Mapping):
        (_, arg), = value.items()
        return list(arg)
    return [value]


def check_scales(path: str, params: Any, entries: Mapping[str, Any], bounds: Mapping[str, Bound]) -> None:
    """That every scale factor an ``EnvConfig.randomize`` group (``entries``: parameter ->
    constant or distribution of factors, checked by ``check_value`` first) can draw gives valid
    parameters: each factor a finite real number, each scaled parameter in its bound over the
    whole range (the bounds are intervals, so both ends of a range suffice), and the parameter
    object (its own cross-field checks) at every combination of the extremes, up to
    ``RANDOMIZE_CORNERS`` of them."""
    ends: dict[str, list[float]] = {}
    for key, value in entries.items():
        where = f"{path}.{key}"
        nominal = getattr(params, key)
        ends[key] = []
        for s in _extremes(value):
            s = value_of(where, s)
            scaled = nominal * s
            if not bounds[key].admits(scaled):
                raise ValueError(f"{where}: the scale factor {s:g} gives {key} = {nominal:g} * {s:g} = {scaled:g}; "
                                 f"{key} must be {bounds[key].describe()}")
            ends[key].append(scaled)
    if math.prod(len(v) for v in ends.values()) > RANDOMIZE_CORNERS:
        return
    for combo in itertools.product(*ends.values()):
        try:
            replace(params, **dict(zip(ends, combo)))
        except ValueError as e:
            raise ValueError(f"{path}: the scale factors can give {dict(zip(ends, combo))}, which is invalid: {e}") \
                from None
