"""Output helpers shared by ``qcar benchmark`` and ``qcar reproduce``: atomic files and figures,
the figure factory, JSON encoding, number formatting and Markdown / terminal tables."""

from __future__ import annotations

import io
import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

__all__ = ["atomic_write", "atomic_savefig", "figure", "dumps", "json_strict", "json_finite", "slug", "fmt_number",
           "fmt_pct", "markdown_row", "markdown_table", "text_table"]

# --------------------------------------------------------------------------- atomic files
# read once at import: os.umask can only be read by setting it
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def atomic_write(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (str as UTF-8) to ``path`` through a temporary file and a rename, so that a
    reader never sees a partial file; the file gets the mode a plain ``open`` would give it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_savefig(fig: Any, path: str | Path, dpi: int = 110) -> None:
    """Save a Matplotlib figure as PNG with :func:`atomic_write`."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write(path, buf.getvalue())


# --------------------------------------------------------------------------- figures
def figure(width: float, height: float, nrows: int = 1, ncols: int = 1, **subplot_kw: Any) -> tuple[Any, Any]:
    """A constrained-layout figure of ``width`` x ``height`` inches and its ``nrows`` x ``ncols``
    axes (always a 2-D array; ``subplot_kw`` goes to ``Figure.subplots``, e.g. ``sharex``).

    The figure has its own Agg canvas, not pyplot's: nothing global is touched, so it works
    headless and from threads."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **subplot_kw)
    return fig, axes


# --------------------------------------------------------------------------- JSON
def _json_default(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def dumps(obj: Any, **kw: Any) -> str:
    """``json.dumps`` that also takes NumPy scalars and arrays (anything else unknown becomes its
    ``str``); NaN and inf are written as JavaScript literals unless ``allow_nan=False``."""
    kw.setdefault("allow_nan", True)
    return json.dumps(obj, default=_json_default, **kw)


def json_strict(obj: Any) -> Any:
    """JSON-safe copy for the benchmark's public files: NaN -> null, ±inf -> "inf" / "-inf"."""
    if isinstance(obj, dict):
        return {k: json_strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_strict(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    return obj


def json_finite(x: Any) -> Any:
    """JSON-safe copy for the reproduction's claims.json: every non-finite float becomes None,
    keys become strings, NumPy scalars Python numbers."""
    if isinstance(x, dict):
        return {str(k): json_finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def slug(s: str) -> str:
    """``s`` as a file-name part: runs of other characters than letters, digits and ``_.-`` become ``-``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", s).strip("-") or "x"


# --------------------------------------------------------------------------- numbers
def fmt_number(x: float | None, scale: float = 1.0) -> str:
    """``x * scale`` with 3-4 significant digits ("–" for None/NaN, "∞" / "-∞" for inf)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    v = x * scale
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 100:
        return f"{v:.1f}"
    if a >= 1:
        return f"{v:.2f}"
    if a >= 0.01:
        return f"{v:.3f}"
    return f"{v:.2e}"


def fmt_pct(p: float | None) -> str:
    """A signed percentage in brackets after a space, " (+12%)" / " (-3.5%)"; "" for None/NaN/inf."""
    if p is None or not math.isfinite(p):
        return ""
    return f" ({p:+.0f}%)" if abs(p) >= 9.95 else f" ({p:+.1f}%)"


# --------------------------------------------------------------------------- tables
_ALIGN = {"l": "---", "r": "--:"}


def markdown_row(cells: Sequence[str]) -> str:
    """One Markdown table line: ``| a | b |``."""
    return "| " + " | ".join(cells) + " |"


def markdown_table(head: Sequence[str], rows: Iterable[Sequence[str]], align: str | None = None) -> str:
    """A Markdown table: the header, the rule and ``rows``; ``align`` has one letter per column,
    ``l`` (``---``, the default) or ``r`` (``--:``)."""
    align = "l" * len(head) if align is None else align
    if len(align) != len(head):
        raise ValueError(f"align {align!r} has {len(align)} columns, the header {len(head)}")
    lines = [markdown_row(head), "|" + "|".join(_ALIGN[a] for a in align) + "|"]
    lines += [markdown_row(r) for r in rows]
    return "\n".join(lines)


def text_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table for the terminal: the first column left-aligned, the others right-aligned,
    two spaces apart, a dashed rule under the header."""
    widths = [max(len(r[j]) for r in [head, *rows]) for j in range(len(head))]

    def line(r: Sequence[str]) -> str:
        return "  ".join(c.ljust(widths[0]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(r))

    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])
