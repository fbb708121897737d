"""The fit figure: force-displacement and force-velocity loops, data vs fit (:func:`plot_fit`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..dampers import response
from .records import Record, as_records
from .result import FitResult


def plot_fit(result: FitResult, records: Record | Iterable[Record], path: str | Path,
             title: str | None = None) -> Path:
    """Force-displacement and force-velocity loops, data (dots) vs fit (lines), one colour per
    voltage; written as PNG (matplotlib's Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    recs = as_records(records)
    fs = result.forces if len(result.forces) == len(recs) else \
        [response(result.params, r.displacement, r.voltage, r.dt, result.substeps) for r in recs]
    levels = sorted({round(float(np.mean(r.voltage)), 6) for r in recs})
    fig = Figure(figsize=(11, 4.4))
    FigureCanvasAgg(fig)
    ax_x, ax_v = fig.subplots(1, 2)
    cmap = _cmap()
    labelled = set()
    for r, f in zip(recs, fs):
        u = round(float(np.mean(r.voltage)), 6)
        c = cmap(levels.index(u) / max(len(levels) - 1, 1))
        m = (r.t - r.t[0]) >= result.discard - 1e-12
        v = r.velocity
        lab = None if u in labelled else f"{u:g} V"
        labelled.add(u)
        for ax, xx in ((ax_x, 1e3 * r.displacement[m]), (ax_v, v[m])):
            ax.plot(xx, r.force[m], ".", ms=1.5, color=c, alpha=0.35)
            ax.plot(xx, f[m], "-", lw=1.1, color=c, label=lab)
    ax_x.set_xlabel("displacement [mm]")
    ax_v.set_xlabel("velocity [m/s]")
    for ax in (ax_x, ax_v):
        ax.set_ylabel("force [N]")
        ax.grid(alpha=0.3)
    ax_v.legend(fontsize=8, title="fit (lines), data (dots)", title_fontsize=8)
    fig.suptitle(title or f"{result.model} fit: relative RMS error {100 * result.rel_rms:.2f} %", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def _cmap() -> Any:
    from matplotlib import colormaps

    return colormaps["viridis"]
