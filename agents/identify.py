"""``qcar identify``: fit a damper model's parameters to force records (``qcar_env.identify``).

    qcar identify --model bouc_wen --data rig.csv                    # default free set and bounds
    qcar identify --model spencer --data rig.csv --free c0a,c0b,alpha_a,alpha_b --starts 8 --seed 1
    qcar identify --config configs/identify/auto_mr.yaml             # the auto_mr preset's fit

The CSV has the columns ``t, displacement, voltage, force`` (SI units) and optionally ``record``
(one record per value). A config (YAML, ``qcar_env.identify.load_config``) names the model, its
start, free set, bounds and fit settings, and either a CSV (``data``) or a target characteristic
(or a damper model) with the strokes and voltages to synthesize (``target``, ``records``). Command-line options
override the config's keys.

Writes ``fit.json`` (the result, the settings and, for a config with ``checks``, the design table),
``report.md`` and ``fit.png`` (hysteresis loops, data vs fit) in ``--out`` (default the config's
``out``, else ``results/identify/<model>``) and prints the report.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="identification config (YAML), e.g. configs/identify/auto_mr.yaml")
    parser.add_argument("--model", help="damper model or preset to fit (bingham, dahl, lugre, bouc_wen, spencer, ...)")
    parser.add_argument("--data", help="CSV with columns t, displacement, voltage, force (and optionally record)")
    parser.add_argument("--free", help="comma-separated parameters to fit (default: the model's identifiable set)")
    parser.add_argument("--starts", type=int, help="number of starts: the start itself plus seeded random ones "
                                                   "(default 4, or the config's)")
    parser.add_argument("--seed", type=int, help="seed of the random starts (default 0, or the config's)")
    parser.add_argument("--discard", type=float, help="seconds at the start of each record left out of the fit")
    parser.add_argument("--weights", choices=["relative", "absolute"], help="residual weights (default relative)")
    parser.add_argument("--out", help="output folder (default: the config's out, else results/identify/<model>)")
    parser.add_argument("--no-figure", dest="figure", action="store_false", help="write no fit.png")


def run(args: argparse.Namespace) -> int:
    from qcar_env import identify as idf

    if args.config is None and (args.model is None or args.data is None):
        raise ValueError("give --config FILE, or --model NAME and --data FILE.csv")
    cfg: dict[str, Any] = dict(idf.load_config(args.config)) if args.config else {"name": args.model}
    if args.model is not None:
        if args.config and args.model != cfg.get("model"):
            cfg.pop("start", None)  # the config's start belongs to its own model
        cfg["model"] = args.model
    if args.data is not None:
        cfg["data"] = args.data
        cfg.pop("target", None)
    for key in ("free", "starts", "seed", "discard", "weights"):
        val = getattr(args, key)
        if val is not None:
            cfg[key] = val
    out = Path(args.out or cfg.get("out") or f"results/identify/{cfg['model']}")
    result, records = idf.identify(cfg)

    title = f"{cfg.get('name', cfg['model'])}: {result.model} fitted to {len(records)} records"
    report = result.report(title)
    payload: dict[str, Any] = {"config": cfg, "fit": result.to_dict()}
    checks = cfg.get("checks")
    if checks:
        sources: dict[str, Any] = {}
        target = idf.target_from_config(cfg)
        if target is not None:
            sources["target"] = target
        sources["fit"] = result.params
        table = idf.design_table(sources, checks.get("velocities", [0.1, 0.2, 0.3]),
                                 checks.get("voltages", [0.0, type(result.params).v_max]),
                                 float(checks.get("frequency", 1.5)))
        payload["design"] = table
        report += "\n### Design table\n\n" + idf.design_markdown(table)
    out.mkdir(parents=True, exist_ok=True)
    (out / "fit.json").write_text(json.dumps(idf.jsonable(payload), indent=1, allow_nan=False) + "\n")
    (out / "report.md").write_text(report)
    files = ["fit.json", "report.md"]
    if args.figure:
        idf.plot_fit(result, records, out / "fit.png", title=title)
        files.append("fit.png")
    print(report)
    print(f"qcar identify: wrote {', '.join(str(out / f) for f in files)}")
    return 0
