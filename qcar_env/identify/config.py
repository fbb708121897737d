"""Identification configs (YAML): :func:`load_config`, the records and target they name
(:func:`records_from_config`, :func:`target_from_config`) and :func:`identify` (a config's fit)."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..dampers import make_damper
from .fitting import fit
from .records import Record, load_records
from .result import FitResult
from .targets import BinghamTarget, synthesize

CONFIG_KEYS = ("name", "description", "model", "start", "free", "bounds", "starts", "seed", "spread", "weights",
               "discard", "substeps", "max_nfev", "data", "target", "records", "checks", "out")


def load_config(path: str | Path) -> dict[str, Any]:
    """An identification config (YAML). Keys: ``model`` (name or preset), ``start`` (parameter
    values), ``free``, ``bounds``, ``starts``, ``seed``, ``spread``, ``weights``, ``discard``,
    ``substeps``, ``max_nfev``, and the data: ``data`` (a CSV path, relative to the config) or
    ``target`` (a :class:`BinghamTarget`'s fields, or ``damper: NAME``) with ``records`` (``voltages``,
    ``strokes``: a list of {frequency, amplitude or velocity}, ``cycles``, ``dt``, ``noise``, ``seed``,
    ``substeps``); ``checks``
    ({frequency, velocities, voltages}: a :func:`design_table` of the target and the fit); ``out``."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such config file: {path}")
    with open(path) as fh:
        cfg = yaml.safe_load(fh) or {}
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: a config must be a mapping")
    unknown = [k for k in cfg if k not in CONFIG_KEYS]
    if unknown:
        raise ValueError(f"{path}: unknown config key{'s' * (len(unknown) > 1)} {unknown}; valid: {list(CONFIG_KEYS)}")
    cfg.setdefault("name", path.stem)
    if cfg.get("data") is not None:
        d = Path(cfg["data"])
        cfg["data"] = str(d if d.is_absolute() or d.exists() else path.parent / d)
    return cfg


def target_from_config(cfg: Mapping[str, Any]) -> BinghamTarget | Any | None:
    """The config's ``target``: a :class:`BinghamTarget` (``law: bingham_plastic`` and its fields),
    a damper (``damper: spencer`` or a damper mapping) whose responses are the data, or None."""
    if cfg.get("target") is None:
        return None
    tgt = dict(cfg["target"])
    if "damper" in tgt:
        if len(tgt) > 1:
            raise ValueError(f"a damper target takes only the key 'damper', got {sorted(tgt)}")
        return make_damper(tgt["damper"])
    law = tgt.pop("law", "bingham_plastic")
    if law != "bingham_plastic":
        raise ValueError(f"unknown target law {law!r}; valid: ['bingham_plastic'] (or a 'damper' target)")
    valid = [f.name for f in fields(BinghamTarget)]
    for k in tgt:
        if k not in valid:
            raise ValueError(f"unknown target key {k!r}; valid: ['law'] + {valid} (or 'damper' alone)")
    return BinghamTarget(**{k: float(v) for k, v in tgt.items()})


def records_from_config(cfg: Mapping[str, Any]) -> list[Record]:
    """The records a config names: its CSV ``data``, or synthetic ones from its ``target``."""
    if cfg.get("data") is not None:
        return load_records(cfg["data"])
    if cfg.get("target") is None:
        raise ValueError("a config needs 'data' (a CSV file) or 'target' (a target characteristic)")
    target = target_from_config(cfg)
    rc = dict(cfg.get("records") or {})
    unknown = [k for k in rc if k not in ("voltages", "strokes", "cycles", "dt", "noise", "seed", "substeps")]
    if unknown:
        raise ValueError(f"unknown records key{'s' * (len(unknown) > 1)} {unknown}; valid: ['voltages', 'strokes', "
                         "'cycles', 'dt', 'noise', 'seed', 'substeps']")
    u_max = target.u_max if isinstance(target, BinghamTarget) else type(target).v_max
    voltages = rc.get("voltages", [0.0, u_max])
    strokes = rc.get("strokes") or [{"frequency": 1.5, "velocity": 0.2}]
    gen = np.random.default_rng(rc.get("seed", 0))
    out: list[Record] = []
    for s in strokes:
        if not isinstance(s, Mapping) or "frequency" not in s:
            raise ValueError(f"a stroke is a mapping with 'frequency' [Hz] and 'amplitude' [m] or 'velocity' [m/s], "
                             f"got {s!r}")
        f = float(s["frequency"])
        if "amplitude" in s:
            a = float(s["amplitude"])
        elif "velocity" in s:
            a = float(s["velocity"]) / (2.0 * math.pi * f)
        else:
            raise ValueError(f"a stroke needs 'amplitude' [m] or 'velocity' [m/s], got {s!r}")
        cycles = float(s.get("cycles", rc.get("cycles", 2)))
        out += synthesize(target, voltages, amplitude=a, frequency=f, cycles=cycles,
                          dt=float(rc.get("dt", 1e-3)), noise=float(rc.get("noise", 0.0)), rng=gen,
                          substeps=int(rc.get("substeps", 10)))
    return out


def identify(cfg: Mapping[str, Any] | str | Path, **overrides: Any) -> tuple[FitResult, list[Record]]:
    """Run a config's identification (``overrides`` replace its keys, e.g. ``starts=2``);
    returns the fit and its records."""
    c = dict(load_config(cfg) if isinstance(cfg, (str, Path)) else cfg)
    c.update({k: v for k, v in overrides.items() if v is not None})
    recs = records_from_config(c)
    model = c.get("model")
    if model is None:
        raise ValueError("a config needs 'model'")
    start = c.get("start") or {}
    spec = make_damper({"model": model, **start}) if start else make_damper(model)
    kw = {k: c[k] for k in ("spread", "weights", "discard", "substeps", "max_nfev") if k in c}
    res = fit(spec, recs, free=c.get("free"), bounds=c.get("bounds"), starts=int(c.get("starts", 4)),
              seed=c.get("seed", 0), **kw)
    return res, recs
