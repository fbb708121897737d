"""The benchmark's tables: ``results.csv``, the Markdown of ``results.md`` (per-scenario tables,
the overview, the oracle and passive_best reports) and the terminal tables."""

from __future__ import annotations

import csv
import io
import math
import re
import textwrap
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ..report import dumps, fmt_number, fmt_pct, markdown_table, text_table
from .cell_env import scenario_env
from .summary import (EXTRA_METRICS, HEADROOM, HIGHER_IS_BETTER, MAIN_METRICS, OVERVIEW_METRICS, oracle_labels,
                      overview, tyre_factor)

if TYPE_CHECKING:
    from .suite import Suite

__all__ = ["CSV_COLUMNS", "DISPLAY", "COMPACT", "DROP_ORDER", "SYMBOLS", "results_csv", "summary_table",
           "overview_table", "terminal_table", "terminal_legend", "public_extras", "results_markdown"]

CSV_COLUMNS: tuple[str, ...] = ("agent", "vehicle", "damper", "scenario", "seed", *MAIN_METRICS, *EXTRA_METRICS,
                                "damper_input", "duration", "road_spec")
#: (column header, scale) of the tables
DISPLAY: dict[str, tuple[str, float]] = {
    "rms_body_displacement": ("rms z_s [mm]", 1e3),
    "peak_body_displacement": ("peak z_s [mm]", 1e3),
    "rms_body_acceleration": ("rms z̈_s [m/s²]", 1.0),
    "wk_rms_body_acceleration": ("a_w Wk [m/s²]", 1.0),
    "rms_travel": ("rms travel [mm]", 1e3),
    "max_travel": ("max travel [mm]", 1e3),
    "rms_tyre_load_ratio": ("rms F_tyre/F_static [%]", 100.0),
    "settling_time": ("settling [s]", 1.0),
    "return": ("return", 1.0),
}


def results_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """``results.csv``: one line per agent x scenario x seed, the columns of CSV_COLUMNS."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: row[k] for k in CSV_COLUMNS})
    return buf.getvalue()


def _best(summary_sc: Mapping[str, Mapping[str, Any]], metric: str) -> set[str]:
    vals = {k: v[metric]["mean"] for k, v in summary_sc.items() if math.isfinite(v[metric]["mean"])}
    if not vals:
        return set()
    best = max(vals.values()) if metric in HIGHER_IS_BETTER else min(vals.values())
    return {k for k, v in vals.items() if np.isclose(v, best, rtol=1e-9, atol=0.0)}


def _columns(summary_sc: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Table metrics: all main metrics but settling time where no row has one."""
    cols = []
    for m in MAIN_METRICS:
        if m == "settling_time" and all(math.isnan(v[m]["mean"]) for v in summary_sc.values()):
            continue
        cols.append(m)
    return cols


def _has_headroom(summary_sc: Mapping[str, Mapping[str, Any]]) -> bool:
    return any(HEADROOM in v for v in summary_sc.values())


def _fmt_headroom(met: Mapping[str, Any]) -> str:
    """The headroom, with † where the row's tyre load is beyond the oracle's limit."""
    hr = met.get(HEADROOM, {})
    h = hr.get("mean", math.nan)
    if h is None or not math.isfinite(h):
        return "–"
    return f"{h:.2f}" + ("" if hr.get("tyre_ok", True) else " †")


def _best_headroom(summary_sc: Mapping[str, Mapping[str, Any]]) -> set[str]:
    """The highest headroom among the causal rows (not the oracle rows) within the tyre limit."""
    vals = {k: v[HEADROOM]["mean"] for k, v in summary_sc.items()
            if HEADROOM in v and v[HEADROOM]["oracle"] != k and v[HEADROOM].get("tyre_ok", True)
            and math.isfinite(v[HEADROOM]["mean"])}
    if not vals:
        return set()
    top = max(vals.values())
    return {k for k, v in vals.items() if np.isclose(v, top, rtol=1e-9, atol=0.0)}


def summary_table(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], scenario: str, *, markdown: bool = True,
                  ci: bool = True) -> str:
    """The markdown table of one scenario: mean ± CI (% vs baseline), best per column in bold."""
    sc = summary[scenario]
    cols = _columns(sc)
    hr = _has_headroom(sc)
    head = ["agent", "damper"] + [DISPLAY[m][0] for m in cols] + (["headroom"] if hr else [])
    best = {m: _best(sc, m) for m in cols}
    best_hr = _best_headroom(sc) if hr else set()
    body = []
    for key, met in sc.items():
        label, damper = key.rsplit("@", 1)
        cells = [label, damper]
        for m in cols:
            s = met[m]
            scale = DISPLAY[m][1]
            txt = fmt_number(s["mean"], scale)
            if ci and math.isfinite(s["ci95"]):
                txt += f" ± {fmt_number(s['ci95'], scale)}"
            if markdown and key in best[m]:
                txt = f"**{txt}**"
            txt += fmt_pct(s["pct_vs_baseline"])
            cells.append(txt)
        if hr:
            txt = _fmt_headroom(met)
            cells.append(f"**{txt}**" if markdown and key in best_hr else txt)
        body.append(cells)
    return markdown_table(head, body, "ll" + "r" * (len(cols) + hr))


#: the terminal table's main columns, in order: (metric, header, scale, legend text)
COMPACT: tuple[tuple[str, str, float, str], ...] = (
    ("wk_rms_body_acceleration", "a_w", 1.0, "ISO 2631-1 Wk-weighted r.m.s. body acceleration [m/s²]"),
    ("pct_a_w", "Δ%", 1.0, "a_w change vs {baseline} [%]"),
    ("rms_body_displacement", "rms z_s", 1e3, "r.m.s. body displacement [mm]"),
    ("peak_body_displacement", "peak z_s", 1e3, "peak body displacement [mm]"),
    ("max_travel", "travel", 1e3, "max suspension travel [mm]"),
    ("rms_tyre_load_ratio", "tyre", 100.0, "r.m.s. dynamic tyre load / static load [%]"),
    ("settling_time", "settle", 1.0, "body settling time (2 % band) [s]"),
    (HEADROOM, "headroom", 1.0,
     "(a_w {baseline} − a_w row) / (a_w {baseline} − a_w oracle): 1 the oracle, 0 {baseline}"),
)
#: the order in which main columns give way when the table is wider than ``width``
DROP_ORDER: tuple[str, ...] = ("rms_body_displacement", "settling_time", "max_travel", "peak_body_displacement")
#: the symbols of the terminal tables and what they mean (in the legend where they appear)
SYMBOLS: dict[str, str] = {
    "*": "best in its column (the lowest{ret}{hr})",
    "∞": "never settled within the episode",
    "†": "mean tyre load beyond the oracle's limit",
    "–": "not defined (the baseline's own Δ%, a settling time without a step)",
}


def _compact_cells(sc: Mapping[str, Mapping[str, Any]], metrics: Sequence[str]) -> list[list[str]]:
    best = {m: _best(sc, m) for m in metrics if m not in (HEADROOM, "pct_a_w")}
    best_hr = _best_headroom(sc) if HEADROOM in metrics else set()
    body = []
    for key, met in sc.items():
        cells = [key]
        for m in metrics:
            if m == "pct_a_w":
                cells.append(fmt_pct(met["wk_rms_body_acceleration"]["pct_vs_baseline"]).strip(" ()") or "–")
            elif m == HEADROOM:
                cells.append(("*" if key in best_hr else "") + _fmt_headroom(met))
            else:
                scale = next(c[2] for c in COMPACT if c[0] == m)
                cells.append(("*" if key in best[m] else "") + fmt_number(met[m]["mean"], scale))
        body.append(cells)
    return body


def terminal_table(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], scenario: str, *, wide: bool = False,
                   width: int = 100) -> str:
    """One scenario's table for the terminal: means, best per column marked ``*``. By default the
    main columns (:data:`COMPACT`; a_w's % vs baseline), fewer (:data:`DROP_ORDER`) where they
    would be wider than ``width``; ``wide``: every metric with its % vs baseline."""
    sc = summary[scenario]
    cols = _columns(sc)
    hr = _has_headroom(sc)
    if not wide:
        metrics = [c[0] for c in COMPACT if c[0] in cols or c[0] == "pct_a_w" or (c[0] == HEADROOM and hr)]
        headers = {c[0]: c[1] for c in COMPACT}
        drop = [m for m in DROP_ORDER if m in metrics]
        while True:
            table = text_table(["agent@damper"] + [headers[m] for m in metrics], _compact_cells(sc, metrics))
            if not drop or max(len(line) for line in table.splitlines()) <= width:
                return table
            metrics.remove(drop.pop(0))
    head = ["agent@damper"] + [DISPLAY[m][0] for m in cols] + (["headroom"] if hr else [])
    best = {m: _best(sc, m) for m in cols}
    best_hr = _best_headroom(sc) if hr else set()
    body = []
    for key, met in sc.items():
        cells = [key]
        for m in cols:
            txt = fmt_number(met[m]["mean"], DISPLAY[m][1]) + fmt_pct(met[m]["pct_vs_baseline"])
            cells.append(("*" if key in best[m] else "") + txt)
        if hr:
            cells.append(("*" if key in best_hr else "") + _fmt_headroom(met))
        body.append(cells)
    return text_table(head, body)


def terminal_legend(tables: Sequence[str], baseline: str, *, wide: bool = False, width: int = 100) -> str:
    """The legend of terminal tables (:func:`terminal_table`): their abbreviated columns with
    units and each symbol they use, wrapped at ``width``."""
    heads = {h for t in tables for h in re.split(r"\s{2,}", t.splitlines()[0].strip())}
    parts = []
    if wide:
        parts.append(f"(±x%): change vs {baseline}")
        if "headroom" in heads:
            parts.append("headroom: " + COMPACT[-1][3].format(baseline=baseline))
    else:
        parts += [f"{h}: {doc.format(baseline=baseline)}" for _, h, _, doc in COMPACT if h in heads]
    # the symbols, looked for in the table bodies (a header holds none of them)
    bodies = "\n".join(line for t in tables for line in t.splitlines()[2:])
    ret = ", the highest return" if wide else ""
    hr = "; headroom: the highest of the causal rows within the tyre limit" if "headroom" in heads else ""
    parts += [f"{sym} {doc.format(ret=ret, hr=hr)}" for sym, doc in SYMBOLS.items()
              if (sym in bodies if sym != "*" else any(c.startswith("*") for c in bodies.split()))]
    if not wide:
        parts.append("--wide: every metric")
    return textwrap.fill("; ".join(parts) + ".", width=width, subsequent_indent="  ")


def overview_table(ov: Mapping[str, Mapping[str, Any]], baseline: str) -> str:
    """The overview's markdown table: mean % vs baseline over the scenarios (wins/scenarios),
    best mean per column in bold, and the mean headroom where there is one."""
    cols = list(OVERVIEW_METRICS)
    hr = any(HEADROOM in v for v in ov.values())
    head = ["agent", "damper"] + [DISPLAY[m][0].split(" [")[0] for m in cols] + (["headroom"] if hr else [])
    best = {}
    for m in cols:
        vals = {k: v[m]["mean_pct"] for k, v in ov.items() if math.isfinite(v[m]["mean_pct"])}
        best[m] = min(vals.values()) if vals else math.nan
    body = []
    for k, v in ov.items():
        label, damper = k.rsplit("@", 1)
        cells = [label, damper]
        for m in cols:
            s = v[m]
            txt = ("–" if not math.isfinite(s["mean_pct"])
                   else f"{fmt_pct(s['mean_pct'])[2:-2]}% ({s['wins']}/{s['n']})")
            if math.isfinite(s["mean_pct"]) and s["mean_pct"] == best[m]:
                txt = f"**{txt}**"
            cells.append(txt)
        if hr:
            h = v.get(HEADROOM, {}).get("mean", math.nan)
            cells.append("–" if h is None or not math.isfinite(h) else f"{h:.2f} ({v[HEADROOM]['n']})")
        body.append(cells)
    return markdown_table(head, body, "ll" + "r" * (len(cols) + hr))


def public_extras(extras: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The cell extras for results.json: without the oracle's voltage sequences (they stay in
    the cells' JSON files)."""
    def strip(x: Any) -> Any:
        if isinstance(x, Mapping):
            return {k: strip(v) for k, v in x.items() if k not in ("voltages", "sweep")}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    return strip(dict(extras))


def _oracle_section(suite: Suite, extras: Mapping[str, Mapping[str, Any]]) -> list[str]:
    head = ["scenario", "row", "seed", "a_w [m/s²]", "passive a_w", "tyre load", "limit",
            "starts (a_w; * converged, ! infeasible)", "best", "iterations", "wall [s]"]
    body = []
    for sc in suite.scenarios:
        for key, ex in extras.get(sc.label, {}).items():
            for r in ex.get("oracle", []):
                starts = ", ".join(f"{st['start']} {st['a_w']:.4f}{'*' if st['converged'] else ''}"
                                   f"{'' if st['feasible'] else '!'}" for st in r["starts"])
                its = sum(int(st["iterations"]) for st in r["starts"])
                body.append([sc.label, key, f"{r['seed']}", f"{r['a_w']:.4f}", f"{r['passive_a_w']:.4f}",
                             f"{100 * r['tyre_load']:.2f} %", f"{100 * r['tyre_limit']:.2f} %", starts,
                             f"{r['best_start']}", f"{its}", f"{r['wall_s']:.1f}"])
    if not body:
        return []
    return ["## Oracle solves", "",
            "Per reported seed: the clairvoyant optimum's a_w and r.m.s. dynamic tyre load ratio (limit: "
            "tyre_factor x the passive suspension's on the same road), the a_w reached from each start, the "
            "start kept, the L-BFGS-B iterations over all starts and the wall time (`qcar_env.oracle`).", "",
            markdown_table(head, body, "llrrrrrllrr"), ""]


def _passive_best_section(suite: Suite, extras: Mapping[str, Mapping[str, Any]]) -> list[str]:
    head = ["scenario", "row", "c* [N s/m]", "a_w (validation)", "passive a_w", "tyre load", "limit", "feasible"]
    body = []
    seeds: list[int] = []
    for sc in suite.scenarios:
        for key, ex in extras.get(sc.label, {}).items():
            r = ex.get("passive_best")
            if not r:
                continue
            seeds = list(r["validation_seeds"])
            body.append([sc.label, key, f"{r['c_star']:.0f}", f"{r['a_w']:.4f}", f"{r['passive_a_w']:.4f}",
                         f"{100 * r['tyre_load']:.2f} %", f"{100 * r['tyre_limit']:.2f} %",
                         "yes" if r["feasible"] else "no"])
    if not seeds:
        return []
    return ["## Best passive damper", "",
            f"`passive_best`: the constant damping c* of least mean a_w over the validation seeds "
            f"{seeds[0]}..{seeds[-1]} ({len(seeds)}; never the reported seeds) with the mean r.m.s. tyre load "
            "ratio within the limit (tyre_factor x the passive suspension's there), per scenario; the reported "
            "seeds then ran on that damper. Validation-seed means:", "",
            markdown_table(head, body, "llrrrrrl"), ""]


def results_markdown(suite: Suite, summary: Mapping[str, Any], config_hash: str, command: str,
                     extras: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """``results.md``: the run's settings, the overview, one table per scenario and the reports
    of the rows that prepare themselves (oracle, passive_best)."""
    from qcar_env import __version__

    extras = extras or {}
    out = [f"# Benchmark `{suite.name}`", ""]
    if suite.description:
        out += [suite.description.strip(), ""]
    gains = f", gains setting `{suite.gains}`" if suite.gains else ""
    out += [f"Command: `{command}`", "",
            f"qcar {__version__}, config hash `{config_hash}`, seeds {suite.seeds[0]}..{suite.seeds[-1]} "
            f"({len(suite.seeds)}), baseline `{suite.baseline}`{gains}. Cells: mean ± 95 % t-interval over seeds "
            f"(scipy.stats.t; none for a single seed), (% vs baseline); best per column in "
            "**bold** (highest for `return`, lowest otherwise). Metrics after the scenario's skip time "
            "(ISO 2631-1 Wk filter over the whole record). `∞`: never settled within the episode (2 % band); "
            "`–`: not defined (the baseline against itself, a settling time without a step).", ""]
    if oracle_labels(suite):
        out += [f"`headroom` = (a_w {suite.baseline} − a_w row) / (a_w {suite.baseline} − a_w oracle), from the "
                "means over the seeds of each row's a_w, against the oracle row on the row's damper (else the "
                "first oracle row): 1 is the clairvoyant optimum, 0 the baseline, negative worse than the "
                "baseline; the highest among the causal rows within the oracle's tyre limit in **bold**; † marks a "
                f"row whose mean r.m.s. tyre load exceeds that limit ({tyre_factor(suite):g} x the "
                f"{suite.baseline}'s; such rows can exceed 1). The overview gives its mean over the scenarios "
                "(and over how many).", ""]
    out += ["## Overview", "",
            f"Change vs `{suite.baseline}` averaged over the scenarios (arithmetic mean of the per-scenario %), "
            f"and in brackets the number of scenarios where the row beat `{suite.baseline}`; best mean in **bold**.",
            "", overview_table(overview(summary, suite.baseline), suite.baseline), ""]
    for sc in suite.scenarios:
        env = scenario_env(suite, sc)
        road = sc.road if isinstance(sc.road, str) else dumps(sc.road, sort_keys=True)
        extra = f", env overrides {sc.env}" if sc.env else ""
        out += [f"## {sc.label}", "",
                f"Road `{road}`, {env.get('episode_seconds', 10.0)} s, skip {sc.skip:g} s{extra}.", "",
                summary_table(summary, sc.label), ""]
    out += _passive_best_section(suite, extras)
    out += _oracle_section(suite, extras)
    return "\n".join(out)
