"""A finished benchmark output folder read back: its suite, per-seed rows, summary and traces, as
:func:`~agents.benchmark.run_benchmark` had them, so that its figures can be drawn again
(``qcar plot``) without running a cell."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .cells import cell_names, config_hash, load_cell
from .suite import Suite, load_suite
from .summary import summarize_suite

__all__ = ["EXPECTED", "StoredBenchmark", "is_benchmark_dir", "suite_from_config", "load_benchmark", "redraw_figures"]

#: what a benchmark output folder holds (``results.json`` or ``config.json``, and ``cells/``)
EXPECTED = "a qcar benchmark output folder (config.json or results.json, and cells/)"


@dataclass
class StoredBenchmark:
    """A benchmark folder's contents: the rebuilt suite, rows, summary and first-seed traces."""

    path: Path
    suite: Suite
    config_hash: str
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    #: scenario -> row key "label@damper" -> trace arrays (t, z_s, voltage, road)
    traces: dict[str, dict[str, dict[str, np.ndarray]]]
    #: whether the rebuilt suite hashes as the stored config (False: a gains file or preset changed since)
    same_config: bool


def _stored_config(path: Path) -> dict[str, Any] | None:
    """The folder's {config_hash, config} from results.json, else config.json; None if neither."""
    for name in ("results.json", "config.json"):
        p = path / name
        if p.is_file():
            try:
                data = json.loads(p.read_text())
            except ValueError as exc:
                raise ValueError(f"{str(p)!r} is not valid JSON ({exc})") from None
            if not (isinstance(data, dict) and isinstance(data.get("config"), dict) and data.get("config_hash")):
                raise ValueError(f"{str(p)!r} has no 'config' and 'config_hash': not {EXPECTED}")
            return data
    return None


def is_benchmark_dir(path: str | Path) -> bool:
    """Whether ``path`` looks like a benchmark output folder (a stored config and ``cells/``)."""
    p = Path(path)
    return p.is_dir() and (p / "cells").is_dir() and any((p / n).is_file() for n in ("results.json", "config.json"))


def suite_from_config(config: Mapping[str, Any]) -> Suite:
    """The suite of a stored resolved config (``Suite.resolved()``, results.json's ``config``)."""
    seeds = [int(s) for s in config["seeds"]]
    if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError(f"stored seeds {seeds} are not consecutive; a suite's seeds are first_seed .. + n - 1")
    data: dict[str, Any] = {
        "name": config["name"], "env": dict(config.get("env") or {}), "baseline": config["baseline"],
        "seeds": len(seeds), "first_seed": seeds[0], "hysteresis": dict(config.get("hysteresis") or {}),
        "plugins": list(config.get("plugins") or []),
        "scenarios": {s["label"]: {"road": s["road"], "env": s.get("env") or {}, "skip": s.get("skip", 0.0),
                                   "step_time": s.get("step_time")} for s in config["scenarios"]},
        "agents": [{"agent": r["agent"], "label": r["label"], "damper": r.get("damper"),
                    "params": r.get("params") or {}} for r in config["rows"]],
    }
    if config.get("gains") is not None:
        data["gains"] = config["gains"]
    if config.get("validation_seeds") is not None:
        data["validation_seeds"] = list(config["validation_seeds"])
    return load_suite(data)


def load_benchmark(path: str | Path) -> StoredBenchmark:
    """Read a benchmark output folder back; ValueError naming the path for anything else, or
    for a cell that is missing (an interrupted run: ``qcar benchmark`` with the same options
    finishes it)."""
    p = Path(path)
    if not p.is_dir():
        raise ValueError(f"{str(p)!r} is not a folder; expected {EXPECTED}")
    stored = _stored_config(p)
    if stored is None or not (p / "cells").is_dir():
        raise ValueError(f"{str(p)!r} is not {EXPECTED}")
    chash = str(stored["config_hash"])
    try:
        suite = suite_from_config(stored["config"])
    except ValueError as exc:
        # e.g. a run:DIR row whose folder has moved: the rows are rebuilt to label and place the cells
        raise ValueError(f"{str(p)!r}: its suite cannot be rebuilt from the stored config: {exc}") from None
    rows: list[dict[str, Any]] = []
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {sc.label: {} for sc in suite.scenarios}
    # run_benchmark's order (cell_names), so that the summary and the figures' colours match
    for _, sc, cid, cell_hash, key in cell_names(suite, chash):
        got = load_cell(p / "cells", cid, cell_hash)
        if got is None:
            raise ValueError(f"{str(p / 'cells')!r} lacks the cell {cid!r} (an interrupted run? "
                             f"{stored.get('command') or 'qcar benchmark'} with the same --out finishes it)")
        rows.extend(got[0])
        traces[sc.label][key] = got[1]
    summary = summarize_suite(suite, rows)
    return StoredBenchmark(p, suite, chash, rows, summary, traces, config_hash(suite.resolved()) == chash)


def _stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_ino, st.st_mtime_ns


def redraw_figures(path: str | Path, out: str | Path | None = None) -> tuple[StoredBenchmark, list[Path]]:
    """Draw a benchmark folder's figures again (``write_figures``) into ``out`` (default: the
    folder); returns what was read and the PNGs written."""
    from .figures import write_figures

    stored = load_benchmark(path)
    dest = Path(out) if out is not None else stored.path
    dest.mkdir(parents=True, exist_ok=True)
    # every figure is written by a rename (report.atomic_write): a new inode and time tell it apart
    before = {q: _stamp(q) for q in dest.glob("*.png")}
    write_figures(stored.suite, stored.summary, stored.traces, dest)
    written = sorted(q for q in dest.glob("*.png") if before.get(q) != _stamp(q))
    return stored, written
