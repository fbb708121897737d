"""MR damper models: one module per model, each with its parameter dataclass (the paper's
table as the default) and its compiled right-hand side.

| name       | equations (paper)   | parameters          | states |
|------------|---------------------|---------------------|--------|
| `passive`  | eq. (1), no damper  | -                   | 0      |
| `bingham`  | eq. (3)             | Table 2             | 0      |
| `dahl`     | eqs. (4)-(5)        | Table 3             | 1 (w)  |
| `lugre`    | eqs. (6)-(8)        | Table 4             | 1 (y)  |
| `bouc_wen` | eqs. (9)-(11)       | Table 5             | 1 (y)  |
| `spencer`  | Spencer et al. 1997 | their Table 1       | 2 (y, z) |
| `variable` | ideal F = c(u) ż    | c_min, c_max        | 0      |

The models are registered in ``registry.MODELS`` (docs/extending.md: adding one). Named parameter sets (``presets.DAMPER_PRESETS``, e.g. ``auto_mr``: a vehicle-scale Bouc-Wen MR
damper) are accepted wherever a model name is.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_fields, damper_bounds
from .bingham import BinghamParams
from .bouc_wen import BoucWenParams
from .dahl import DahlParams
from .lugre import LuGreParams
from .passive import PassiveParams
from .spencer import SpencerParams
from .variable import VariableParams
from .presets import DAMPER_PRESETS
from .registry import PARAMS

DamperParams = Union[PassiveParams, BinghamParams, DahlParams, LuGreParams, BoucWenParams, SpencerParams,
                     VariableParams]

#: name -> parameter class (``registry.MODELS``); the class defaults are the published tables.
DAMPERS: dict[str, type] = dict(PARAMS)

#: the paper's four MR models
PAPER_MODELS: tuple[str, ...] = ("bingham", "dahl", "lugre", "bouc_wen")

__all__ = ["DAMPERS", "PAPER_MODELS", "DamperParams", "make_damper", "response", "hysteresis", "BinghamParams",
           "DahlParams", "LuGreParams", "BoucWenParams", "SpencerParams", "PassiveParams", "VariableParams",
           "DAMPER_PRESETS"]


def make_damper(damper: str | DamperParams | Mapping[str, Any] | None = None) -> DamperParams:
    """Damper parameters from a model name, a params object or a mapping
    (``{"model": "bouc_wen", "alpha_b": 40000}``); a preset name (``DAMPER_PRESETS``) stands for its
    parameter set, alone or as a mapping's ``model``."""
    if damper is None:
        return BoucWenParams()
    if isinstance(damper, tuple(DAMPERS.values())):
        return damper
    if isinstance(damper, str):
        if damper in DAMPER_PRESETS:
            return DAMPER_PRESETS[damper]
        if damper not in DAMPERS:
            raise ValueError(f"unknown damper {damper!r}; valid dampers: {list(DAMPERS)}, presets: "
                             f"{list(DAMPER_PRESETS)}")
        return DAMPERS[damper]()
    if isinstance(damper, Mapping):
        name = damper.get("model")
        if name is None:
            raise ValueError(f"a damper mapping needs a 'model' key; valid models: {list(DAMPERS)}, presets: "
                             f"{list(DAMPER_PRESETS)}")
        if not isinstance(name, str):
            raise ValueError(f"damper.model must be a damper name, got {name!r}")
        base = make_damper(name)
        # each value checked, ``damper.<key>`` named (``checks``); then the model's cross-field checks
        values = check_fields("damper", damper, damper_bounds(base), extra=("model",))
        try:
            return replace(base, **values)
        except ValueError as e:
            raise ValueError(f"damper: {e}") from None
    raise ValueError(f"damper must be a name, a params object or a mapping, got {type(damper).__name__}")


def response(damper: str | DamperParams | Mapping[str, Any], displacement: ArrayLike,
             voltage: float | ArrayLike, dt: float, substeps: int = 10) -> np.ndarray:
    """Force series [N] of a damper driven by a prescribed relative displacement series [m].

    The displacement is sampled every ``dt`` seconds and taken piecewise linear in between;
    ``voltage`` [V] is a constant or a series of the same length held over each interval. The
    damper's internal states start at zero. The equations are the models' own compiled
    right-hand sides, integrated by RK4 with ``substeps`` sub-steps per sample.
    """
    from .core import response_kernel

    p = make_damper(damper).pack()
    x = np.ascontiguousarray(displacement, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"displacement must be a non-empty 1-D series, got shape {x.shape}")
    u = np.broadcast_to(np.asarray(voltage, dtype=np.float64), x.shape).copy()
    if not (np.isfinite(x).all() and np.isfinite(u).all()):
        raise ValueError("displacement and voltage must be finite")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    if int(substeps) < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps!r}")
    force, _ = response_kernel(p, x, u, float(dt), int(substeps))
    return force


def hysteresis(damper: str | DamperParams | Mapping[str, Any], amplitude: float, frequency: float,
               voltages: Sequence[float], cycles: int = 3, last: int = 1, samples_per_cycle: int = 400,
               dt: float | None = None) -> tuple[np.ndarray, np.ndarray, dict[float, np.ndarray]]:
    """Hysteresis loops: (x, v, {voltage: force}) over the last ``last`` of ``cycles`` cycles of a
    relative displacement x = amplitude sin(2π frequency t), driven through :func:`response`.

    Sampled ``samples_per_cycle`` times a cycle, or every ``dt`` seconds when given.
    """
    if dt is None:
        h = 1.0 / (frequency * samples_per_cycle)
        t = np.arange(cycles * samples_per_cycle + 1) * h
        sel = t >= t[-1] - last / frequency - 1e-12
    else:
        h = float(dt)
        t = np.arange(0.0, cycles / frequency + 0.5 * h, h)
        sel = t >= (cycles - last) / frequency - 1e-12
    w = 2.0 * np.pi * frequency
    x = amplitude * np.sin(w * t)
    v = amplitude * w * np.cos(w * t)
    return x[sel], v[sel], {float(u): response(damper, x, float(u), h)[sel] for u in voltages}
