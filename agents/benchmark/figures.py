"""The benchmark's figures: body displacement time histories per scenario, the % vs baseline
bars and the hysteresis loops of every MR damper the rows use."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ..report import atomic_savefig, dumps, figure, slug
from .cell_env import cell_config, damper_label
from .cells import config_hash
from .tables import DISPLAY

if TYPE_CHECKING:
    from .suite import Scenario, Suite

__all__ = ["write_figures"]


def _row_is_constant(suite: Suite, label: str) -> bool:
    row = next((r for r in suite.rows if r.label == label), None)
    if row is None:
        return False
    return bool(getattr(suite.agent(row), "constant", False))


def _plot_time_histories(suite: Suite, sc: Scenario, traces: Mapping[str, dict[str, np.ndarray]],
                         path: Path) -> None:
    """Body displacement of the first seed vs time on one scenario: the baseline against the
    constant-voltage rows in one panel, against the controllers in another."""
    base = [k for k in traces if k.split("@")[0] == suite.baseline]
    const = [k for k in traces if k not in base and _row_is_constant(suite, k.rsplit("@", 1)[0])]
    ctrl = [k for k in traces if k not in base and k not in const]
    panels = [(t, g) for t, g in (("constant voltage / damper models", const), ("controllers", ctrl)) if g]
    if not panels:
        panels = [("", [])]
    fig, axes = figure(9.0, 3.0 * len(panels), len(panels), 1, sharex=True)
    for ax, (title, keys) in zip(axes[:, 0], panels):
        for k in base:
            tr = traces[k]
            ax.plot(tr["t"], 1e3 * tr["z_s"], color="k", lw=1.4, label=k.replace("@", " @ "))
        for k in keys:
            tr = traces[k]
            ax.plot(tr["t"], 1e3 * tr["z_s"], lw=0.9, label=k.replace("@", " @ "))
        ax.set_ylabel("body displacement z_s [mm]")
        ax.set_title(f"{sc.label}: {title} (seed {suite.seeds[0]})", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    atomic_savefig(fig, path)


def _plot_improvement(suite: Suite, summary: Mapping[str, Any], path: Path, clip: float = 200.0) -> None:
    """Grouped bars of % vs the baseline per scenario (bars beyond ±``clip`` % are cut and labelled)."""
    metrics = ("wk_rms_body_acceleration", "rms_body_displacement", "rms_tyre_load_ratio")
    scen = [s.label for s in suite.scenarios]
    keys: list[str] = []
    for s in scen:
        for k in summary[s]:
            if k.split("@")[0] != suite.baseline and k not in keys:
                keys.append(k)
    fig, axes = figure(max(8.0, 0.9 * len(scen) + 0.25 * len(keys)) + 2.5, 2.8 * len(metrics), len(metrics), 1,
                       sharex=True)
    width = 0.8 / max(1, len(keys))
    x = np.arange(len(scen))
    for ax, m in zip(axes[:, 0], metrics):
        for j, k in enumerate(keys):
            vals = np.array([summary[s].get(k, {}).get(m, {}).get("pct_vs_baseline", math.nan) for s in scen], float)
            xs = x - 0.4 + (j + 0.5) * width
            shown = np.clip(np.nan_to_num(vals, nan=0.0), -clip, clip)
            ax.bar(xs, shown, width, label=k.replace("@", " @ ") if ax is axes[0, 0] else None, color=f"C{j % 10}",
                   hatch="//" if j >= 10 else None)
            for xi, v in zip(xs, vals):
                if math.isfinite(v) and abs(v) > clip:
                    ax.text(xi, math.copysign(clip, v), f"{v:+.0f}", rotation=90, fontsize=6, ha="center",
                            va="top" if v > 0 else "bottom")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(-105.0, clip * 1.05)
        ax.set_ylabel(f"{DISPLAY[m][0].split(' [')[0]}\n% vs {suite.baseline}")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_title(f"benchmark {suite.name}: change vs {suite.baseline} (negative = better; "
                         f"bars cut at ±{clip:g} %)", fontsize=10)
    axes[-1, 0].set_xticks(x, scen, rotation=30, ha="right", fontsize=8)
    fig.legend(loc="outside right upper", fontsize=7)
    atomic_savefig(fig, path)


def _dampers_in_use(suite: Suite) -> dict[str, tuple[Any, float]]:
    """tag -> (damper params, v_max) of every MR damper the rows use (tag: the model name, with a
    parameter hash when one model appears with different parameters)."""
    found: dict[str, tuple[Any, float]] = {}
    for sc in suite.scenarios:
        for r in suite.rows:
            cfg = cell_config(suite, r, sc, suite.agent(r))
            if cfg.damper.name != "passive":
                key = dumps({"model": cfg.damper.name, **cfg.damper.__dict__, "v_max": cfg.voltage_max},
                            sort_keys=True)
                found.setdefault(key, (cfg.damper, cfg.voltage_max))
    names = [damper_label(d) for d, _ in found.values()]
    return {(n if names.count(n) == 1 else f"{n}_{config_hash(k)[:6]}"): (d, v)
            for n, (k, (d, v)) in zip(names, found.items())}


def _plot_hysteresis(damper: Any, v_max: float, amplitude: float, frequency: float, path: Path) -> None:
    """Force vs displacement and vs velocity of a damper on a sine stroke at 0, v_max/2 and v_max."""
    from qcar_env.dampers import hysteresis, make_damper

    d = make_damper(damper)
    x, v, forces = hysteresis(d, amplitude, frequency, np.linspace(0.0, v_max, 3), last=1, samples_per_cycle=400)
    fig, axes = figure(9.0, 3.6, 1, 2)
    for j, (u, f) in enumerate(forces.items()):
        axes[0, 0].plot(1e3 * x, 1e-3 * f, color=f"C{j}", label=f"{u:g} V")
        axes[0, 1].plot(v, 1e-3 * f, color=f"C{j}", label=f"{u:g} V")
    axes[0, 0].set_xlabel("displacement [mm]")
    axes[0, 1].set_xlabel("velocity [m/s]")
    for ax in axes[0]:
        ax.set_ylabel("force [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{d.name}: hysteresis on {1e3 * amplitude:g} mm, {frequency:g} Hz sine (last cycle)", fontsize=10)
    atomic_savefig(fig, path)


def write_figures(suite: Suite, summary: Mapping[str, Any], traces: Mapping[str, Mapping[str, dict[str, np.ndarray]]],
                  out: Path) -> None:
    """Every figure of a run into ``out``: ``fig_<scenario>.png``, ``improvement.png`` and
    ``hysteresis_<damper>.png``."""
    for sc in suite.scenarios:
        _plot_time_histories(suite, sc, traces[sc.label], out / f"fig_{slug(sc.label)}.png")
    _plot_improvement(suite, summary, out / "improvement.png")
    for tag, (damper, v_max) in _dampers_in_use(suite).items():
        _plot_hysteresis(damper, v_max, suite.hysteresis["amplitude"], suite.hysteresis["frequency"],
                        out / f"hysteresis_{slug(tag)}.png")
