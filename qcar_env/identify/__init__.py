"""Damper identification: fit any damper model's parameters to measured (or synthetic) force records.

A :class:`Record` is one test-rig run: time t [s] (uniform spacing), relative displacement [m],
voltage [V] (constant or a series) and damper force [N]. :func:`fit` adjusts the free parameters of
a damper model (:data:`qcar_env.dampers.DAMPERS`) so that :func:`qcar_env.dampers.response` driven
by each record's displacement and voltage reproduces its force, for several records (e.g. several
voltages and strokes) at once:

- least squares (``scipy.optimize.least_squares``, trust-region reflective, bounds) on residuals
  (model - data) / w_r, w_r = the record's RMS force (``weights="relative"``, every record counts
  alike) or 1 (``"absolute"``);
- in scaled parameters: ln p for a parameter whose lower bound is > 0, p itself otherwise
  (``x_scale="jac"``);
- several starts: the given start (``x0`` / the params object) and ``starts - 1`` seeded random
  starts in the bounds (within a factor ``spread`` of the start); the best cost wins;
- standard errors from the Jacobian at the optimum: cov = s^2 (J^T J)^-1, s^2 = sum r^2 / (m - p),
  95 % intervals from Student's t in the scaled parameter (so a log-scaled parameter's interval is
  multiplicative and stays positive).

The model is evaluated only through :func:`qcar_env.dampers.response` (the models' compiled
right-hand sides); this package holds no model equation. Tied parameters are respected: Spencer's
``beta`` follows ``gamma`` (its class needs gamma = beta, n = 2).

The package's modules, one job each: ``records`` (:class:`Record`, CSV files), ``targets``
(:class:`BinghamTarget`, :func:`synthesize`), ``fitting`` (parameter spaces, :func:`fit`),
``result`` (:class:`FitResult`, its report), ``plot`` (:func:`plot_fit`), ``design``
(:func:`equivalent_damping`, :func:`peak_force`, design tables) and ``config`` (YAML configs,
:func:`identify`).

See ``docs/identification.md``; the command line is ``qcar identify``.
"""

from __future__ import annotations

# the public names of the former single module qcar_env/identify.py: its __all__ below, plus
# CSV_COLUMNS, DT_RTOL, DamperLike, ForceLaw and CONFIG_KEYS (public there, outside __all__)
from .records import CSV_COLUMNS, DT_RTOL, MIN_SAMPLES, Record, load_records, save_records  # noqa: F401
from .targets import BinghamTarget, DamperLike, ForceLaw, synthesize  # noqa: F401
from .result import FitResult, jsonable
from .fitting import DEFAULT_BOUNDS, DEFAULT_FREE, FIXED, TIED, fit
from .plot import plot_fit
from .design import design_markdown, design_table, equivalent_damping, peak_force
from .config import CONFIG_KEYS, identify, load_config, records_from_config, target_from_config  # noqa: F401

__all__ = [
    "Record", "BinghamTarget", "FitResult", "jsonable", "DEFAULT_FREE", "DEFAULT_BOUNDS", "TIED", "FIXED",
    "MIN_SAMPLES",
    "load_records", "save_records", "synthesize", "fit", "plot_fit", "equivalent_damping", "peak_force",
    "design_table", "design_markdown", "load_config", "records_from_config", "target_from_config", "identify",
]
