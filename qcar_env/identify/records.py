"""Force records: :class:`Record` (one test-rig run, validated on construction) and their CSV
files (:func:`load_records`, :func:`save_records`)."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
from numpy.typing import ArrayLike

#: a record needs at least this many samples
MIN_SAMPLES = 20
#: relative tolerance on the spacing of t
DT_RTOL = 1e-3
CSV_COLUMNS = ("t", "displacement", "voltage", "force")


def _column(name: str, values: ArrayLike, label: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"record {label}: column {name!r} must be 1-D, got shape {a.shape}")
    bad_nan, bad_inf = int(np.isnan(a).sum()), int(np.isinf(a).sum())
    if bad_nan:
        raise ValueError(f"record {label}: column {name!r} has {bad_nan} NaN value{'s' * (bad_nan != 1)}")
    if bad_inf:
        raise ValueError(f"record {label}: column {name!r} has {bad_inf} infinite value{'s' * (bad_inf != 1)}")
    a = a.copy()
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Record:
    """One force record: uniform time t [s], relative displacement [m], voltage [V] (a constant or
    a series held over each sample) and damper force [N]; validated on construction (ValueError
    naming the column)."""

    t: np.ndarray
    displacement: np.ndarray
    voltage: np.ndarray
    force: np.ndarray
    name: str = "1"

    def __post_init__(self) -> None:
        label = self.name
        t = _column("t", self.t, label)
        n = t.size
        if n < MIN_SAMPLES:
            raise ValueError(f"record {label}: column 't' has {n} samples, at least {MIN_SAMPLES} are needed")
        x = _column("displacement", self.displacement, label)
        f = _column("force", self.force, label)
        u = np.asarray(self.voltage, dtype=np.float64)
        u = _column("voltage", np.full(n, float(u)) if u.ndim == 0 else u, label)
        for col, a in (("displacement", x), ("voltage", u), ("force", f)):
            if a.size != n:
                raise ValueError(f"record {label}: column {col!r} has {a.size} values but column 't' has {n}")
        d = np.diff(t)
        if not (d > 0).all():
            k = int(np.argmax(~(d > 0)))
            raise ValueError(f"record {label}: column 't' is not increasing (t[{k + 1}] = {float(t[k + 1])!r} after "
                             f"t[{k}] = {float(t[k])!r})")
        dt = (t[-1] - t[0]) / (n - 1)
        dev = np.abs(d - dt).max()
        if dev > DT_RTOL * dt:
            raise ValueError(f"record {label}: column 't' is not uniformly spaced (spacing {d.min():.6g} to "
                             f"{d.max():.6g} s; a record needs one sampling interval)")
        for name, a in (("t", t), ("displacement", x), ("voltage", u), ("force", f)):
            object.__setattr__(self, name, a)
        object.__setattr__(self, "name", str(label))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Sampling interval [s]."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def level(self) -> float | None:
        """The record's voltage if it is constant, else None."""
        return float(self.voltage[0]) if np.all(self.voltage == self.voltage[0]) else None

    @property
    def velocity(self) -> np.ndarray:
        """Central-difference velocity [m/s] (the convention of ``dampers.response``)."""
        return np.gradient(self.displacement, self.dt)

    @property
    def rms_force(self) -> float:
        """RMS of the measured force [N]."""
        return float(np.sqrt(np.mean(self.force ** 2)))


def as_records(records: Record | Iterable[Record]) -> list[Record]:
    out = [records] if isinstance(records, Record) else list(records)
    if not out:
        raise ValueError("no records given")
    for r in out:
        if not isinstance(r, Record):
            raise ValueError(f"records must be Record objects, got {type(r).__name__}")
    return out


def load_records(path: str | Path) -> list[Record]:
    """Records from a CSV file with the columns ``t, displacement, voltage, force`` (SI units) and
    optionally ``record`` (rows with the same value form one record, in order of appearance).
    Lines starting with ``#`` are comments."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such data file: {path}")
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.reader(lines)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ValueError(f"{path}: empty file") from None
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column{'s' * (len(missing) > 1)} {', '.join(map(repr, missing))}; "
                         f"the file has {header}, needed: {list(CSV_COLUMNS)} (+ optional 'record')")
    idx = {c: header.index(c) for c in CSV_COLUMNS}
    rec_col = header.index("record") if "record" in header else None
    groups: dict[str, dict[str, list[float]]] = {}
    for lineno, row in enumerate(reader, start=2):
        key = row[rec_col].strip() if rec_col is not None and rec_col < len(row) else "1"
        g = groups.setdefault(key, {c: [] for c in CSV_COLUMNS})
        for c, i in idx.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                g[c].append(float(cell) if cell else math.nan)
            except ValueError:
                raise ValueError(f"{path}: line {lineno}: column {c!r} holds {cell!r}, not a number") from None
    if not groups:
        raise ValueError(f"{path}: no data rows")
    out = []
    for key, g in groups.items():
        try:
            out.append(Record(g["t"], g["displacement"], g["voltage"], g["force"], name=key))
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return out


def save_records(records: Record | Iterable[Record], path: str | Path) -> Path:
    """Write records to one CSV file (``record, t, displacement, voltage, force``; exact round trip
    through :func:`load_records`)."""
    recs = as_records(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("record",) + CSV_COLUMNS)
    for r in recs:
        for row in zip(r.t, r.displacement, r.voltage, r.force):
            w.writerow([r.name] + [repr(float(v)) for v in row])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(buf.getvalue())
    return path
