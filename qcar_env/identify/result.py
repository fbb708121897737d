"""The outcome of a fit: :class:`FitResult` (values, confidence, errors, starts; ``to_dict`` and
the Markdown ``report``) and :func:`jsonable`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np


def jsonable(obj: Any) -> Any:
    """``obj`` with tuples as lists, numpy scalars as Python numbers, non-finite floats as None and
    mapping keys as strings."""
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in obj]
    return obj


@dataclass
class FitResult:
    """The outcome of :func:`fit`.

    Attributes:
        model: the model name. params: the fitted params object. start: the first start's params.
        free: the fitted parameter names. values, stderr: fitted values and standard errors
            (delta method; None where not identifiable or at a bound). ci95: 95 % intervals (low, high).
        at_bound: free parameters that ended on a bound.
        records: per record {name, voltage, samples, rms_force, rms_error, rel_rms}.
        voltages: the same pooled per constant voltage.
        rel_rms: overall relative RMS error: sqrt(mean over samples of (error / record RMS force)^2).
        starts: per start {start, x0, status, success, message, cost, nfev, rel_rms}; best: its index.
        correlation: correlation matrix of the free parameters (rows/columns in ``free`` order).
        weights, discard, substeps, dof, residual_std: fit settings and residual statistics.
        forces: the fitted force series per record (not in ``to_dict``).
    """

    model: str
    params: Any
    start: Any
    free: tuple[str, ...]
    values: dict[str, float]
    stderr: dict[str, float | None]
    ci95: dict[str, tuple[float, float] | None]
    at_bound: tuple[str, ...]
    records: list[dict[str, Any]]
    voltages: list[dict[str, Any]]
    rel_rms: float
    starts: list[dict[str, Any]]
    best: int
    correlation: list[list[float | None]]
    weights: str
    discard: float
    substeps: int
    dof: int
    residual_std: float
    bounds: dict[str, tuple[float, float]]
    forces: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def fixed(self) -> dict[str, float]:
        """The parameters that were not fitted (tied ones included)."""
        return {f.name: float(getattr(self.params, f.name)) for f in fields(self.params) if f.name not in self.free}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (non-finite numbers as None)."""
        return jsonable({
            "model": self.model,
            "params": {f.name: float(getattr(self.params, f.name)) for f in fields(self.params)},
            "free": list(self.free),
            "fixed": self.fixed,
            "values": self.values,
            "stderr": self.stderr,
            "ci95": {k: (list(v) if v is not None else None) for k, v in self.ci95.items()},
            "at_bound": list(self.at_bound),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "start": {f.name: float(getattr(self.start, f.name)) for f in fields(self.start)},
            "rel_rms": self.rel_rms,
            "records": self.records,
            "voltages": self.voltages,
            "starts": self.starts,
            "best": self.best,
            "correlation": self.correlation,
            "weights": self.weights,
            "discard": self.discard,
            "substeps": self.substeps,
            "dof": self.dof,
            "residual_std": self.residual_std,
        })

    def report(self, title: str | None = None) -> str:
        """Markdown report: errors per voltage and record, parameters with confidence, starts."""
        lines = [f"## {title or f'Identification of the {self.model} model'}", "",
                 f"Overall relative RMS force error: **{100 * self.rel_rms:.2f} %** ({len(self.records)} records, "
                 f"{self.weights} weights, {len(self.free)} free parameters, {self.dof} degrees of freedom, "
                 f"best of {len(self.starts)} starts: #{self.best}).", "",
                 "| voltage [V] | records | RMS force [N] | RMS error [N] | relative |", "|---|---|---|---|---|"]
        for v in self.voltages:
            lines.append(f"| {v['voltage']:g} | {v['records']} | {v['rms_force']:.4g} | {v['rms_error']:.4g} | "
                         f"{100 * v['rel_rms']:.2f} % |")
        lines += ["", "| parameter | value | std. error | 95 % interval | start | bounds |",
                  "|---|---|---|---|---|---|"]
        for k in self.free:
            se, ci = self.stderr[k], self.ci95[k]
            se_s = f"{se:.3g}" if se is not None else ("at bound" if k in self.at_bound else "not identifiable")
            ci_s = f"{ci[0]:.4g} .. {ci[1]:.4g}" if ci is not None else "—"
            b = self.bounds[k]
            lines.append(f"| {k} | {self.values[k]:.5g} | {se_s} | {ci_s} | {getattr(self.start, k):.4g} | "
                         f"{b[0]:.3g} .. {b[1]:.3g} |")
        fixed = ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items())
        lines += ["", f"Fixed: {fixed or '—'}.", "", "<details><summary>records and starts</summary>", "",
                  "| record | voltage [V] | samples | RMS force [N] | RMS error [N] | relative |",
                  "|---|---|---|---|---|---|"]
        for r in self.records:
            volt = "varying" if r["voltage"] is None else f"{r['voltage']:g}"
            lines.append(f"| {r['name']} | {volt} | {r['samples']} | {r['rms_force']:.4g} | {r['rms_error']:.4g} | "
                         f"{100 * r['rel_rms']:.2f} % |")
        lines += ["", "| start | status | cost | evaluations | relative RMS | message |", "|---|---|---|---|---|---|"]
        for s in self.starts:
            cost = "—" if s["cost"] is None or not math.isfinite(s["cost"]) else f"{s['cost']:.4g}"
            rel = "—" if s["rel_rms"] is None or not math.isfinite(s["rel_rms"]) else f"{100 * s['rel_rms']:.2f} %"
            lines.append(f"| {s['start']}{' (best)' if s['start'] == self.best else ''} | {s['status']} | {cost} | "
                         f"{s['nfev']} | {rel} | {s['message']} |")
        lines += ["", "</details>", ""]
        return "\n".join(lines)
