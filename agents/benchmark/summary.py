"""Benchmark statistics: per scenario and row the mean and 95 % t-interval of every metric over
the seeds, the % vs the baseline and the headroom to the oracle; the overview over scenarios."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:
    from .suite import Suite

__all__ = ["summarize_suite", "MAIN_METRICS", "EXTRA_METRICS", "HIGHER_IS_BETTER", "HEADROOM", "HEADROOM_METRIC", "OVERVIEW_METRICS",
           "t_interval", "oracle_labels", "tyre_factor", "summarize_results", "overview"]

#: the metrics of the tables (lower is better except ``return``)
MAIN_METRICS: tuple[str, ...] = (
    "rms_body_displacement", "peak_body_displacement", "rms_body_acceleration", "wk_rms_body_acceleration",
    "rms_travel", "max_travel", "rms_tyre_load_ratio", "settling_time", "return",
)
EXTRA_METRICS: tuple[str, ...] = ("vdv_body_acceleration", "crest_factor", "lift_off_fraction", "energy_dissipated",
                                  "mean_voltage")
HIGHER_IS_BETTER = {"return"}
HEADROOM = "headroom"
HEADROOM_METRIC = "wk_rms_body_acceleration"
OVERVIEW_METRICS: tuple[str, ...] = ("wk_rms_body_acceleration", "rms_body_acceleration", "rms_body_displacement",
                                     "peak_body_displacement", "max_travel", "rms_tyre_load_ratio")


def t_interval(values: Sequence[float]) -> tuple[float, float]:
    """Mean and 95 % t-interval half-width (NaN for one seed; inf/NaN values propagate)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    if not np.all(np.isfinite(x)):
        m = float(np.mean(x)) if not np.any(np.isnan(x)) else math.nan
        return m, math.nan
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, math.nan
    half = float(stats.t.ppf(0.975, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return mean, half


def oracle_labels(suite: Suite) -> list[str]:
    """Labels of the suite's oracle rows (agent ``oracle``)."""
    return [r.label for r in suite.rows if r.agent == "oracle"]


def tyre_factor(suite: Suite) -> float:
    """The first oracle row's tyre_factor (1.1 without one)."""
    for r in suite.rows:
        if r.agent == "oracle":
            p = getattr(suite.agent(r), "params", None)
            return float(getattr(p, "tyre_factor", 1.1))
    return 1.1


def summarize_suite(suite: Suite, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """:func:`summarize_results` of a suite's per-seed rows: its baseline, oracle rows and tyre factor."""
    return summarize_results(rows, suite.baseline, oracle=oracle_labels(suite), tyre_factor=tyre_factor(suite))



def _headroom_reference(keys: Sequence[str], key: str, oracle: Sequence[str]) -> str | None:
    """The oracle row a row is measured against: the oracle on the row's damper, else the first."""
    cands = [k for k in keys if k.rsplit("@", 1)[0] in oracle]
    if not cands:
        return None
    damper = key.rsplit("@", 1)[1]
    return next((k for k in cands if k.rsplit("@", 1)[1] == damper), cands[0])


def summarize_results(rows: list[dict[str, Any]], baseline: str, oracle: Sequence[str] | str | None = None,
                      tyre_factor: float = 1.1) -> dict[str, dict[str, dict[str, Any]]]:
    """scenario -> row key "label@damper" -> metric -> {mean, ci95, pct_vs_baseline, n}.

    With ``oracle`` (the label(s) of the oracle rows) present in a scenario, every row there also
    gets ``headroom`` -> {mean, oracle, n}: (ā_b - ā) / (ā_b - ā_o), ā the row's mean a_w
    (``wk_rms_body_acceleration``) over the seeds, ā_b the baseline's and ā_o the oracle's (the
    oracle row on the row's damper, else the first oracle row); 1 for the oracle, 0 for the
    baseline, NaN where ā_b <= ā_o. ``tyre_ok``: whether the row's mean r.m.s. tyre load ratio is
    within ``tyre_factor`` times the baseline's (the oracle's limit); rows beyond it can exceed 1."""
    groups: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r in rows:
        groups.setdefault(r["scenario"], {}).setdefault(f"{r['agent']}@{r['damper']}", []).append(r)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for sc, by_row in groups.items():
        base_key = next((k for k in by_row if k.split("@")[0] == baseline), None)
        out[sc] = {}
        for key, rs in by_row.items():
            out[sc][key] = {}
            for m in (*MAIN_METRICS, *EXTRA_METRICS):
                mean, ci = t_interval([float(r[m]) for r in rs])
                pct = math.nan
                if base_key is not None and key != base_key:
                    b = t_interval([float(r[m]) for r in by_row[base_key]])[0]
                    if math.isfinite(b) and math.isfinite(mean) and b != 0:
                        pct = 100.0 * (mean - b) / abs(b)
                out[sc][key][m] = {"mean": mean, "ci95": ci, "pct_vs_baseline": pct, "n": len(rs)}
        if oracle and base_key is not None:
            labels = [oracle] if isinstance(oracle, str) else list(oracle)
            b = out[sc][base_key][HEADROOM_METRIC]["mean"]
            for key in by_row:
                ref = _headroom_reference(list(by_row), key, labels)
                if ref is None:
                    continue
                o = out[sc][ref][HEADROOM_METRIC]["mean"]
                x = out[sc][key][HEADROOM_METRIC]["mean"]
                h = math.nan
                if key == base_key:
                    h = 0.0
                elif key == ref:
                    h = 1.0 if b > o else math.nan
                elif all(math.isfinite(v) for v in (b, o, x)) and b > o:
                    h = (b - x) / (b - o)
                tl = out[sc][key]["rms_tyre_load_ratio"]["mean"]
                tl_b = out[sc][base_key]["rms_tyre_load_ratio"]["mean"]
                ok = bool(math.isfinite(tl) and tl <= tyre_factor * tl_b * (1 + 1e-3))
                out[sc][key][HEADROOM] = {"mean": h, "ci95": math.nan, "pct_vs_baseline": math.nan,
                                          "n": len(by_row[key]), "oracle": ref, "tyre_ok": ok}
    return out


def overview(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], baseline: str) -> dict[str, dict[str, Any]]:
    """row key -> metric -> {mean_pct, median_pct, wins, n}: the scenario-wise % vs baseline averaged
    over the scenarios the row ran (arithmetic mean and median), and the number of scenarios where the
    row beat the baseline."""
    keys: list[str] = []
    for sc in summary.values():
        keys += [k for k in sc if k not in keys and k.split("@")[0] != baseline]
    out: dict[str, dict[str, Any]] = {}
    for k in keys:
        out[k] = {}
        for m in OVERVIEW_METRICS:
            p = [sc[k][m]["pct_vs_baseline"] for sc in summary.values() if k in sc]
            p = [x for x in p if math.isfinite(x)]
            out[k][m] = {"mean_pct": float(np.mean(p)) if p else math.nan,
                         "median_pct": float(np.median(p)) if p else math.nan,
                         "wins": int(sum(x < 0 for x in p)), "n": len(p)}
        if any(HEADROOM in sc.get(k, {}) for sc in summary.values()):
            h = [sc[k][HEADROOM]["mean"] for sc in summary.values() if HEADROOM in sc.get(k, {})]
            h = [x for x in h if x is not None and math.isfinite(x)]
            out[k][HEADROOM] = {"mean": float(np.mean(h)) if h else math.nan,
                                "median": float(np.median(h)) if h else math.nan, "n": len(h)}
    return out
