"""``qcar reproduce``: re-run the paper's section-4 simulations and check each of its claims.

Eshkabilov, "Modeling and simulation of non-linear and hysteresis behavior of magneto-rheological
dampers in the example of quarter-car model" (Dynamics & Control Lab, Tashkent) compares
the passive suspension, eq. (1), with the semi-active one, eq. (2), where U_c is one of four MR
damper models (Bingham, Dahl, LuGre, Bouc-Wen) at 5 V with the parameters of Tables 1-5, on five
road excitations (white noise, a 0.075 m step, 0.075 m sines at 2.1 and 20.8 Hz, the 20.8 Hz sine
plus Gaussian noise). This module

1. simulates every (wiring, damper, road) combination with :func:`qcar_env.simulation.rollout`
   (the env's compiled kernel; one batched rollout per damper configuration, the roads and noise
   seeds as the batch),
2. reduces each body-displacement record to the measures defined in :data:`DEFINITIONS`,
3. turns the paper's six claims (C1-C6, :data:`CLAIMS`) into numeric checks with the thresholds
   of :data:`THRESHOLDS` and a verdict from :func:`verdict` (never written by hand),
4. re-evaluates all verdicts under the choices the paper leaves open (:data:`SENSITIVITY`) and
   explains the failures from the physics (small-amplitude modes of the kernel's linearised
   right-hand side, a 0.5-4 Hz sine sweep, the hysteresis loops' force levels),
5. writes ``claims.md``, ``claims.json`` and PNG figures (body displacement vs time in the
   spirit of figures 10-19, hysteresis loops like figure 3, a summary chart, the sweep).

See ``docs/reproduction.md`` for the results and the discussion.

``python -m agents.cli reproduce --out results/reproduce`` or ``qcar reproduce``. Programmatic:
:func:`reproduce` returns the same data as ``claims.json``.

Modules: :mod:`~agents.reproduce.paper` (the paper's setup, the sensitivity variants, the rollout
plan), :mod:`~agents.reproduce.claims` (thresholds, rules, claims, verdicts),
:mod:`~agents.reproduce.measures`, :mod:`~agents.reproduce.simulate`,
:mod:`~agents.reproduce.physics` (modes, physics notes, hysteresis loops),
:mod:`~agents.reproduce.claims_md` (``claims.md``) and :mod:`~agents.reproduce.figures`; this one
runs them (:func:`reproduce`) and holds the CLI.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any, Sequence

from ..report import atomic_write, json_finite
from .claims import (CLAIMS, THRESHOLDS, about, evaluate_claims, is_better, is_stable, much_better, slightly_better,
                     slightly_poorer, under, verdict, within_band)
from .claims_md import write_claims_md
from .figures import hysteresis_figure, summary_figure, sweep_figure, time_figure
from .measures import DEFINITIONS, aggregate, metrics_for, variant_metrics
from .paper import (ALL_DAMPERS, CONTROL_DT, DEFAULT_DURATION, DEFAULT_SEEDS, EXCITATIONS, MODELS, SEED_BASE,
                    SENSITIVITY, SIM_DT, VOLTAGE, excitation_road, parse_wiring, plan, sweep_tasks)
from .physics import hysteresis_peaks, linear_modes, physics_notes
from .simulate import frequency_sweep, progress_bar, simulate_all

__all__ = [
    "MODELS", "ALL_DAMPERS", "EXCITATIONS", "THRESHOLDS", "DEFINITIONS", "CLAIMS", "SENSITIVITY",
    "verdict", "is_better", "much_better", "slightly_better", "slightly_poorer", "about", "under",
    "is_stable", "within_band", "evaluate_claims", "linear_modes", "physics_notes", "reproduce", "add_arguments",
    "run",
]


def reproduce(out: str | Path = "results/reproduce", wiring: str | Sequence[str] = "both",
              duration: float = DEFAULT_DURATION, n_seeds: int = DEFAULT_SEEDS, sensitivity: bool = True,
              figures: bool = True, progress: bool = True) -> dict[str, Any]:
    """Run the reproduction, write ``claims.md``, ``claims.json`` and figures into ``out`` and
    return the report (the contents of ``claims.json``)."""
    from qcar_env.roads.spec import resolve

    t_start = time.perf_counter()
    wirings = parse_wiring(wiring) if isinstance(wiring, str) else tuple(wiring)
    for w in wirings:
        parse_wiring(w)
    duration = float(duration)
    if not (math.isfinite(duration) and duration >= 3.0):
        raise ValueError(f"duration must be >= 3 s (the step is at 1 s, measures need 2 s windows), got {duration!r}")
    if int(n_seeds) < 1:
        raise ValueError(f"seeds must be >= 1, got {n_seeds!r}")
    n_seeds = int(n_seeds)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    n_fig = (len(EXCITATIONS) * len(wirings) + len(MODELS) + 1 + int(sensitivity)) if figures else 0
    n_tasks = len(plan(wirings, n_seeds, sensitivity)) + (len(sweep_tasks(wirings)) if sensitivity else 0)
    bar = progress_bar(n_tasks + n_fig, progress, "qcar reproduce")
    measures, traces = simulate_all(wirings, duration, n_seeds, sensitivity, progress, bar=bar)
    sweep = frequency_sweep(wirings, bar) if sensitivity else None

    metrics = {w: metrics_for(measures, w) for w in wirings}
    claims = {w: evaluate_claims(metrics[w]) for w in wirings}
    sens: dict[str, Any] = {}
    if sensitivity:
        for name in SENSITIVITY:
            verdicts, changed = {}, []
            for w in wirings:
                vc = evaluate_claims(variant_metrics(measures, w, name))
                verdicts[w] = [c["verdict"] for c in vc]
                for c0, c1 in zip(claims[w], vc):
                    if c0["verdict"] != c1["verdict"]:
                        changed.append(f"{w} {c0['id']} {c0['verdict']} -> {c1['verdict']}")
            sens[name] = {"text": SENSITIVITY[name]["text"], "verdicts": verdicts, "changed": changed}

    fig_files: list[str] = []
    if figures:
        for w in wirings:
            for e in EXCITATIONS:
                name = f"time_{e}_{w}.png"
                bar.set_postfix_str(name, refresh=False)
                time_figure(out / name, traces, w, e, duration)
                fig_files.append(name)
                bar.update(1)
        for d in MODELS:
            name = f"hysteresis_{d}.png"
            hysteresis_figure(out / name, d)
            fig_files.append(name)
            bar.update(1)
        summary_figure(out / "summary.png", metrics)
        fig_files.append("summary.png")
        bar.update(1)
        if sweep is not None:
            sweep_figure(out / "frequency_response.png", sweep)
            fig_files.append("frequency_response.png")
            bar.update(1)
    bar.close()

    per_row: dict[str, Any] = {}
    for (w, d, v, e), rows in measures.items():
        entry = {"mean": aggregate(rows)}
        if v == "base":
            entry["per_seed"] = rows
        per_row.setdefault(w, {}).setdefault(d, {}).setdefault(v, {})[e] = entry
    report: dict[str, Any] = {
        "paper": "Eshkabilov, Modeling and simulation of non-linear and hysteresis behavior of "
                 "magneto-rheological dampers in the example of quarter-car model",
        "settings": {"wirings": list(wirings), "duration": duration, "n_seeds": n_seeds,
                     "seeds": [SEED_BASE + i for i in range(n_seeds)], "voltage": VOLTAGE, "sim_dt": SIM_DT,
                     "control_dt": CONTROL_DT, "sensitivity": bool(sensitivity),
                     "excitations": {e: {"road": resolve(excitation_road(e, SEED_BASE if v["random"] else None)),
                                         "label": v["label"]} for e, v in EXCITATIONS.items()}},
        "thresholds": dict(THRESHOLDS),
        "definitions": dict(DEFINITIONS),
        "claims": claims,
        "metrics": metrics,
        "measures": per_row,
        "sensitivity": sens,
        "linear_modes": {w: {d: linear_modes(d, w) for d in ALL_DAMPERS} for w in wirings},
        "physics": physics_notes(),
        "hysteresis_peaks": hysteresis_peaks(),
        "frequency_sweep": sweep,
        "figures": fig_files,
    }
    report["runtime_s"] = time.perf_counter() - t_start
    write_claims_md(out / "claims.md", report)
    atomic_write(out / "claims.json", json.dumps(json_finite(report), indent=1))
    return report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``qcar reproduce``."""
    parser.add_argument("--out", default="results/reproduce", help="output folder (default: results/reproduce)")
    parser.add_argument("--wiring", default="both", choices=["relative", "sprung", "both"],
                        help="damper input: relative (physical, z_s - z_u), sprung (the paper's Simulink wiring, "
                             "z_s) or both (default)")
    parser.add_argument("--duration", type=float, default=DEFAULT_DURATION,
                        help=f"simulated seconds per run (default {DEFAULT_DURATION:g}; >= 15 to see Dahl's 13 s "
                             "settling claim)")
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                        help=f"noise realisations per random road (default {DEFAULT_SEEDS}, seeds from {SEED_BASE})")
    parser.add_argument("--no-sensitivity", dest="sensitivity", action="store_false",
                        help="skip the sensitivity study of the unspecified choices")
    parser.add_argument("--no-figures", dest="figures", action="store_false", help="write no PNG figures")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """``qcar reproduce``: run the reproduction with the options and print each wiring's verdicts."""
    report = reproduce(args.out, args.wiring, args.duration, args.seeds, args.sensitivity, args.figures,
                       args.progress)
    out = Path(args.out)
    print(f"qcar reproduce: {report['runtime_s']:.1f} s, wrote {out / 'claims.md'}, {out / 'claims.json'} "
          f"and {len(report['figures'])} figures")
    for w, cl in report["claims"].items():
        print(f"  {w:8s} " + "  ".join(f"{c['id']}: {c['verdict']}" for c in cl))
    return 0
