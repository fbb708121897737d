"""The reproduction's figures: body displacement vs time (cf. the paper's figures 10-19), the
hysteresis loops (cf. fig. 3), the RMS summary chart and the frequency sweep."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..report import atomic_savefig, figure
from .paper import (ALL_DAMPERS, COLORS, EXCITATIONS, HYST_AMPLITUDE, HYST_FREQUENCY, LABELS, MODELS, SEED_BASE,
                    WIRING_LABELS)
from .physics import hysteresis_loops

__all__ = ["time_figure", "hysteresis_figure", "summary_figure", "sweep_figure"]


def time_figure(path: Path, traces: Mapping, wiring: str, excitation: str, duration: float) -> None:
    """Body displacement vs time: passive against each model (figures 10-19 of the paper)."""
    fig, axes = figure(11, 7, 2, 2, sharex=True, sharey=True)
    t, zp, road = traces[(wiring, "passive", excitation)]
    info = EXCITATIONS[excitation]
    for ax, d in zip(axes.flat, MODELS):
        _, zd, _ = traces[(wiring, d, excitation)]
        if excitation == "step":
            ax.plot(t, 1e3 * road, color="k", lw=0.8, ls=":", label="road")
        ax.plot(t, 1e3 * zp, color=COLORS["passive"], lw=0.8, label="passive")
        ax.plot(t, 1e3 * zd, color=COLORS[d], lw=0.8, label=f"{LABELS[d]} (5 V)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(LABELS[d], fontsize=10)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("body displacement z_s [mm]")
    axes[0, 0].set_xlim(0, duration)
    fig.suptitle(f"{info['label']} (cf. paper fig. {info['figure']})\n{WIRING_LABELS[wiring]}, 5 V, "
                 f"Tables 1-5" + (f", noise seed {SEED_BASE}" if info["random"] else ""), fontsize=11)
    atomic_savefig(fig, path)


def hysteresis_figure(path: Path, damper: str) -> None:
    """Force vs displacement and force vs velocity under a prescribed sine stroke (cf. fig. 3)."""
    x, v, forces = hysteresis_loops(damper)
    fig, axes = figure(11, 4.6, 1, 2)
    ax_x, ax_v = axes[0]
    for (u, f), ls in zip(forces.items(), ("-", "--", "-.", ":")):
        ax_x.plot(1e3 * x, 1e-3 * f, ls=ls, lw=1.3, label=f"{u:g} V")
        ax_v.plot(v, 1e-3 * f, ls=ls, lw=1.3, label=f"{u:g} V")
    ax_x.set_xlabel("relative displacement z [mm]")
    ax_v.set_xlabel("relative velocity dz/dt [m/s]")
    for ax in (ax_x, ax_v):
        ax.set_ylabel("damper force F_mr [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{LABELS[damper]} model: hysteresis under z = {1e3 * HYST_AMPLITUDE:g} mm "
                 f"sin(2 pi {HYST_FREQUENCY:g} Hz t), last of 3 cycles (cf. paper fig. 3)", fontsize=11)
    atomic_savefig(fig, path)


def summary_figure(path: Path, metrics_by_wiring: Mapping) -> None:
    """RMS body displacement of each model relative to passive, per excitation and wiring."""
    wirings = list(metrics_by_wiring)
    fig, axes = figure(11, 3.8 * len(wirings), len(wirings), 1, sharex=True)
    axes = axes[:, 0]
    exc = list(EXCITATIONS)
    xs = np.arange(len(exc))
    bw = 0.2
    for ax, w in zip(axes, wirings):
        m = metrics_by_wiring[w]
        for j, d in enumerate(MODELS):
            r = [m[d][e]["rms"] / m["passive"][e]["rms"] for e in exc]
            ax.bar(xs + (j - 1.5) * bw, r, bw, color=COLORS[d], label=LABELS[d])
        ax.axhline(1.0, color="k", lw=1, ls="--", label="passive = 1")
        ax.set_yscale("log")
        ax.set_ylabel("RMS z_s / RMS z_s passive [-]")
        ax.set_title(WIRING_LABELS[w], fontsize=10)
        ax.grid(True, axis="y", alpha=0.3, which="both")
        ax.legend(fontsize=8, ncol=5, loc="upper left")
    axes[-1].set_xticks(xs, [EXCITATIONS[e]["label"].split(" (")[0].replace(" + ", "\n+ ") for e in exc], fontsize=8)
    fig.suptitle("Body displacement RMS relative to the passive suspension (below 1: the MR model is better)",
                 fontsize=11)
    atomic_savefig(fig, path)


def sweep_figure(path: Path, sweep: Mapping[str, Any]) -> None:
    """Body amplitude ratio vs road-sine frequency (explains C4: Bouc-Wen's resonance near 2.1 Hz)."""
    wirings = list(sweep["ratio"])
    fig, axes = figure(11, 4.6, 1, len(wirings), sharey=True)
    axes = axes[0]
    f = np.asarray(sweep["freqs_hz"])
    for ax, w in zip(axes, wirings):
        for d in ALL_DAMPERS:
            ax.plot(f, sweep["ratio"][w][d], marker="o", ms=3, lw=1.2, color=COLORS[d], label=LABELS[d])
        ax.axvline(2.1, color="k", ls="--", lw=1, label="2.1 Hz (paper)")
        ax.set_xlabel("road sine frequency [Hz] (amplitude 75 mm)")
        ax.set_title(WIRING_LABELS[w], fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("body amplitude / road amplitude [-]")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Steady-state body response to 75 mm road sines at 5 V (last {sweep['tail']:g} s of "
                 f"{sweep['duration']:g} s)", fontsize=11)
    atomic_savefig(fig, path)

