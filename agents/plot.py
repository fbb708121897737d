"""``qcar plot``: draw a finished folder's figures again from its stored files, running nothing.

    qcar plot results/default                      # a benchmark folder: fig_<scenario>.png, improvement.png,
                                                   # hysteresis_<damper>.png (from cells/ and config.json)
    qcar plot runs/ppo_seed0                       # a `qcar train` run: learning_curves.png (eval/evaluations.npz)
                                                   # and training_curves.png (TensorBoard's rollout/ep_rew_mean)
    qcar plot runs/ppo_s0 runs/ppo_s1 --out figs   # several runs: one curve per algorithm and env id
                                                   # (mean and min-max over the seeds)

``--out`` is where the figures go (default: the folder itself; several runs need it).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .benchmark.stored import EXPECTED as BENCHMARK_EXPECTED
from .benchmark.stored import is_benchmark_dir, redraw_figures
from .report import atomic_savefig, figure
from .train import plot_learning_curves

__all__ = ["RUN_EXPECTED", "is_run_dir", "tensorboard_scalars", "plot_runs", "plot", "add_arguments", "run"]

RUN_EXPECTED = "a qcar train run folder (metadata.json with eval/evaluations.npz or TensorBoard logs in tb/)"
#: the TensorBoard scalar of the training curve: the mean return of the last 100 training episodes (VecMonitor)
TRAIN_TAG = "rollout/ep_rew_mean"


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` holds a ``qcar train`` run's metadata.json."""
    meta = Path(path) / "metadata.json"
    if not meta.is_file():
        return False
    try:
        return "algo" in json.loads(meta.read_text())
    except ValueError:
        return False


def tensorboard_scalars(run_dir: str | Path, tag: str = TRAIN_TAG) -> tuple[np.ndarray, np.ndarray]:
    """(steps, values) of one scalar over every TensorBoard log under ``run_dir/tb``, by step
    (empty arrays when there is none)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    steps: list[int] = []
    values: list[float] = []
    for d in sorted({p.parent for p in (Path(run_dir) / "tb").rglob("events.out.tfevents.*")}):
        acc = EventAccumulator(str(d), size_guidance={"scalars": 0})  # 0: keep every event
        acc.Reload()
        if tag in acc.Tags().get("scalars", []):
            for ev in acc.Scalars(tag):
                steps.append(int(ev.step))
                values.append(float(ev.value))
    order = np.argsort(steps, kind="stable")
    return np.asarray(steps, dtype=np.int64)[order], np.asarray(values, dtype=float)[order]


def _run_label(meta: dict[str, Any]) -> str:
    return f"{meta['algo']} {meta['env_id']}"


def plot_runs(run_dirs: Sequence[str | Path], out: str | Path) -> list[Path]:
    """The learning curves of ``qcar train`` runs into ``out``: ``learning_curves.png`` (validation
    return, one curve per algorithm and env id) and ``training_curves.png`` (training episode
    return per run), each where the runs have the data; ValueError naming a run that has neither."""
    groups: dict[str, list[Path]] = {}
    train_curves: list[tuple[str, np.ndarray, np.ndarray]] = []
    for d in map(Path, run_dirs):
        if not is_run_dir(d):
            raise ValueError(f"{str(d)!r} is not {RUN_EXPECTED}")
        meta = json.loads((d / "metadata.json").read_text())
        has_eval = (d / "eval" / "evaluations.npz").is_file()
        if has_eval:
            groups.setdefault(_run_label(meta), []).append(d)
        steps, values = tensorboard_scalars(d)
        if steps.size:
            train_curves.append((f"{_run_label(meta)} seed {meta.get('seed')}", steps, values))
        if not has_eval and not steps.size:
            raise ValueError(f"{str(d)!r} has no learning curve to draw: no eval/evaluations.npz (it ran no "
                             f"evaluation) and no {TRAIN_TAG!r} in TensorBoard logs under tb/ (no finished episode)")
    dest = Path(out)
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    if groups:
        written.append(plot_learning_curves(groups, dest / "learning_curves.png"))
    if train_curves:
        fig, axes = figure(7.0, 4.2)
        ax = axes[0, 0]
        for label, steps, values in train_curves:
            ax.plot(steps, values, marker="." if steps.size < 20 else None, label=label)
        ax.set_xlabel("env steps")
        ax.set_ylabel("training episode return (mean of the last 100)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8)
        atomic_savefig(fig, dest / "training_curves.png")
        written.append(dest / "training_curves.png")
    return written


def plot(paths: Sequence[str | Path], out: str | Path | None = None, echo: Any = None) -> list[Path]:
    """Figures of benchmark folders (drawn again from their cells) and of run folders (their
    learning curves, together) into ``out`` (default: each folder itself); the PNGs written.
    ``echo`` (e.g. ``print``) gets a note where a benchmark's config has changed since its run."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("give a benchmark output folder or a qcar train run folder")
    benchmarks: list[Path] = []
    runs: list[Path] = []
    for p in paths:
        if is_benchmark_dir(p):
            benchmarks.append(p)
        elif is_run_dir(p):
            runs.append(p)
        elif not p.exists():
            raise ValueError(f"{str(p)!r} does not exist; expected {BENCHMARK_EXPECTED} or {RUN_EXPECTED}")
        else:
            raise ValueError(f"{str(p)!r} is neither {BENCHMARK_EXPECTED} nor {RUN_EXPECTED}")
    if out is not None and len(benchmarks) + bool(runs) > 1:
        raise ValueError(f"one --out for {len(benchmarks)} benchmark folder(s) and {len(runs)} run(s): their "
                         "figures would overwrite each other; plot one benchmark at a time")
    if out is None and len(runs) > 1:
        raise ValueError(f"{len(runs)} run folders plot into one figure: give --out")
    written: list[Path] = []
    for p in benchmarks:
        if echo is not None:
            echo(f"{p}: drawing the benchmark's figures from its cells ...")
        stored, figs = redraw_figures(p, out)
        if not stored.same_config and echo is not None:
            echo(f"note: {p} was run with a config that no longer hashes the same (a gains file, preset or "
                 "qcar version changed since); its figures use the stored results and today's suite")
        written += figs
    if runs:
        written += plot_runs(runs, out if out is not None else runs[0])
    return written


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``qcar plot``."""
    parser.add_argument("paths", nargs="+", metavar="DIR",
                        help="a qcar benchmark output folder (results/<suite>) or qcar train run folder(s)")
    parser.add_argument("--out", default=None, help="folder for the figures (default: the folder itself)")


def run(args: argparse.Namespace) -> int:
    """``qcar plot``: draw the figures and print where they went."""
    written = plot(args.paths, args.out, echo=print)
    for p in written:
        print(f"wrote {p}")
    return 0
