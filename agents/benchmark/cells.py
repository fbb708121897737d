"""Benchmark cells: one row on one scenario, all seeds in one batched rollout; each finished cell
is cached under ``cells/`` with the hash of the config that made it and a checksum of its
content, and the output folder remembers its config, so a re-run resumes, a different config is
refused and a damaged cell is computed again."""

from __future__ import annotations

import hashlib
import inspect
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from qcar_env.config import EnvConfig

from ..report import atomic_write, dumps, slug
from .cell_env import cell_config, damper_label, scenario_env, step_time, vehicle_label

if TYPE_CHECKING:
    from .suite import Row, Scenario, Suite

__all__ = ["ConfigMismatchError", "DamagedCellError", "StaleCellError", "config_hash", "cell_id", "run_cell",
           "cell_task", "cell_names", "warm_kernels", "rows_problem", "cell_checksum", "load_cell", "save_cell", "check_out_dir",
           "Mapper"]

#: ``mapper(fn, arglists) -> [fn(*a) for a in arglists]`` in order (``agents.distributed.ray_map`` runs them as tasks)
Mapper = Callable[[Callable[..., Any], Sequence[Sequence[Any]]], list]


class ConfigMismatchError(ValueError):
    """The output folder holds results of a different benchmark config."""


def config_hash(obj: Any) -> str:
    """16 hex digits of the SHA-256 of ``obj``'s JSON with sorted keys (``Suite.resolved()``
    gives the suite's config hash)."""
    return hashlib.sha256(dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def cell_id(row_label: str, damper: str, scenario: str) -> str:
    """A cell's name: ``<row>@<damper>__<scenario>``."""
    return f"{row_label}@{damper}__{scenario}"


def cell_names(suite: Suite, suite_hash: str) -> list[tuple[Row, Scenario, str, str, str]]:
    """Every cell of ``suite`` in the outputs' order (each scenario's rows): (row, scenario,
    cell id, cell hash under the suite's config hash, row key ``<label>@<damper>``)."""
    names = []
    for sc in suite.scenarios:
        for r in suite.rows:
            damper = damper_label(cell_config(suite, r, sc, suite.agent(r)).damper)
            cid = cell_id(r.label, damper, sc.label)
            names.append((r, sc, cid, config_hash({"config": suite_hash, "cell": cid}), f"{r.label}@{damper}"))
    return names


def run_cell(suite: Suite, row: Row, sc: Scenario, extra: dict[str, Any] | None = None, *,
             mapper: Mapper | None = None) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """One rollout (all seeds batched) of a row on a scenario: per-seed metric rows and the first
    seed's body displacement / voltage trace.

    An agent with ``prepare(cfg, seeds, roads, suite=, scenario=)`` gets the cell's env config,
    seeds and roads first (the oracle solves its sequences there); an EnvConfig it returns
    replaces the cell's (same damper model). ``agent.cell_extra()`` (where defined) is merged into
    ``extra``, which the benchmark stores with the cell. ``mapper`` goes to a ``prepare`` that takes
    one (the oracle maps its per-seed solves with it); the results do not depend on it."""
    from qcar_env.metrics import summarize
    from qcar_env.simulation import rollout

    agent = row.make()
    cfg = cell_config(suite, row, sc, agent)
    agent.bind(list(cfg.obs_names), cfg)
    damper = damper_label(cfg.damper)
    roads = [sc.road] * len(suite.seeds)
    prepare = getattr(agent, "prepare", None)
    if callable(prepare):
        kw: dict[str, Any] = {}
        if mapper is not None and "mapper" in inspect.signature(prepare).parameters:
            kw["mapper"] = mapper
        new = prepare(cfg, list(suite.seeds), roads, suite=suite, scenario=sc, **kw)
        if new is not None:
            if not isinstance(new, EnvConfig) or new.damper.name != cfg.damper.name:
                raise ValueError(f"{row.label}: prepare() must return None or an EnvConfig with the cell's damper "
                                 f"model {cfg.damper.name!r}")
            cfg = new
            agent.bind(list(cfg.obs_names), cfg)
    traj = rollout(cfg, agent, suite.seeds, roads=roads, record="substep")
    report = getattr(agent, "cell_extra", None)
    if extra is not None and callable(report):
        extra.update(report() or {})
    vehicle = cfg.vehicle
    vname = vehicle_label(scenario_env(suite, sc).get("vehicle"))
    rows = []
    for i, seed in enumerate(suite.seeds):
        tr = traj.select(i)
        spec = traj.road_spec[i]
        st = sc.step_time if sc.step_time is not None else step_time(spec)
        m = summarize(tr, traj.dt, vehicle.static_load, skip=sc.skip, step_time=st)
        rows.append({"agent": row.label, "vehicle": vname, "damper": damper, "scenario": sc.label,
                     "seed": int(seed), **m, "damper_input": cfg.damper_input,
                     "duration": float(cfg.episode_seconds), "road_spec": dumps(spec, sort_keys=True)})
    # the figures need no more than a few thousand points per trace
    k = max(1, int(math.ceil(traj.t.shape[1] / 4000)))
    trace = {"t": traj.t[0, ::k].astype(np.float32), "z_s": traj.z_s[0, ::k].astype(np.float32),
             "voltage": traj.voltage[0, ::k].astype(np.float32), "road": traj.road[0, ::k].astype(np.float32)}
    return rows, trace


def cell_task(suite: Suite, row_index: int, scenario_index: int, mapper: Mapper | None = None
              ) -> tuple[list[dict[str, Any]], dict[str, np.ndarray], dict[str, Any]]:
    """:func:`run_cell` of ``suite.rows[row_index]`` on ``suite.scenarios[scenario_index]`` as a
    worker runs it (the suite's plugins imported first): (rows, trace, extra)."""
    from .suite import import_plugins

    import_plugins(suite.plugins)
    extra: dict[str, Any] = {}
    rows, trace = run_cell(suite, suite.rows[row_index], suite.scenarios[scenario_index], extra, mapper=mapper)
    return rows, trace, extra


class DamagedCellError(ValueError):
    """A cached cell that cannot be trusted (unreadable, truncated, edited, wrong rows): the
    benchmark reports it by path and computes the cell again."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: damaged ({reason})")
        self.path = path
        self.reason = reason


class StaleCellError(DamagedCellError):
    """A cached cell without a checksum (written by a qcar before the cells had one): computed again."""


def rows_problem(rows: Any, agent: str, scenario: str, seeds: Sequence[int], columns: Sequence[str] = ()) -> str | None:
    """Why ``rows`` are not a cell's rows (one per seed, in order, of ``agent`` on ``scenario``,
    with every key of ``columns``), or None."""
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        return "rows are not a list of records"
    if len(rows) != len(seeds):
        return f"{len(rows)} rows for {len(seeds)} seeds"
    for r, seed in zip(rows, seeds):
        got = (r.get("agent"), r.get("scenario"), r.get("seed"))
        if got != (agent, scenario, int(seed)):
            return f"row (agent, scenario, seed) {got} where {(agent, scenario, int(seed))} belongs"
        missing = [c for c in columns if c not in r]
        if missing:
            return f"row of seed {seed} lacks {missing}"
    return None


def cell_checksum(rows: Any, extra: Any, trace: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of a cell's content: the canonical JSON (sorted keys) of its rows and extra, then
    each trace array's name, dtype, shape and bytes (sorted by name)."""
    h = hashlib.sha256(dumps({"rows": rows, "extra": extra or {}}, sort_keys=True).encode())
    for k in sorted(trace):
        a = np.ascontiguousarray(trace[k])
        h.update(dumps([k, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def warm_kernels(suite: Suite, cells: Sequence[tuple[Row, Scenario]]) -> int:
    """Compile (or load from numba's cache) the kernels of ``cells`` before they run: one
    control step of each distinct (env config, road) of them, so that a progress bar's rate
    is not the compiler's. Returns the number of rollouts (what ``prepare`` changes is left to
    the cell)."""
    from qcar_env.simulation import rollout

    seen: set[tuple[str, str]] = set()
    for row, sc in cells:
        cfg = cell_config(suite, row, sc, suite.agent(row))
        key = (repr(cfg), dumps(sc.road, sort_keys=True))
        if key not in seen:
            seen.add(key)
            rollout(cfg, None, list(suite.seeds[:1]), roads=[sc.road], duration=cfg.control_dt)
    return len(seen)


def load_cell(cells: Path, cid: str, chash: str, extra: dict[str, Any] | None = None, *,
              expect: Callable[[Any], str | None] | None = None, require_checksum: bool = False
              ) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]] | None:
    """A finished cell's (rows, trace) from ``cells``, None if it is not there; its stored extra
    is merged into ``extra``. A cell of another config (hash) raises ConfigMismatchError; an
    unreadable, truncated or edited one (its checksum, :func:`cell_checksum`) and one whose rows
    ``expect(rows)`` finds wrong (a reason, else None) raise DamagedCellError. A cell without a
    checksum (written before there was one) raises StaleCellError with ``require_checksum``
    (the benchmark computes it again), else loads unverified (``qcar plot`` of an older folder)."""
    jp, npz = cells / f"{slug(cid)}.json", cells / f"{slug(cid)}.npz"
    if not jp.exists():
        return None  # never finished (the JSON is written last); a lone npz is overwritten
    try:
        with open(jp, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DamagedCellError(jp, f"unreadable JSON: {exc}") from None
    if not isinstance(data, dict) or not all(k in data for k in ("cell_hash", "rows")):
        raise DamagedCellError(jp, "missing keys 'cell_hash' / 'rows'")
    if data.get("cell_hash") != chash:
        raise ConfigMismatchError(f"cell {str(jp)!r} was made by a different config (hash {data.get('cell_hash')} "
                                  f"!= {chash}); use another --out or delete the folder")
    if "checksum" not in data and require_checksum:
        raise StaleCellError(jp, "no checksum: written by an older qcar")
    if not npz.exists():
        raise DamagedCellError(npz, "missing")
    try:
        with np.load(npz, allow_pickle=False) as z:
            trace = {k: z[k] for k in z.files}
    except Exception as exc:  # a truncated zip raises BadZipFile, EOFError, ValueError, OSError, ...
        raise DamagedCellError(npz, f"unreadable: {type(exc).__name__}: {exc}") from None
    if "checksum" in data and cell_checksum(data["rows"], data.get("extra"), trace) != data["checksum"]:
        raise DamagedCellError(jp, "checksum mismatch")
    problem = expect(data["rows"]) if expect is not None else None
    if problem:
        raise DamagedCellError(jp, problem)
    if extra is not None:
        extra.update(data.get("extra") or {})
    return data["rows"], trace


def save_cell(cells: Path, cid: str, chash: str, rows: list[dict[str, Any]], trace: dict[str, np.ndarray],
              extra: Mapping[str, Any] | None = None) -> None:
    """Store a finished cell: its trace (``.npz``), then its rows, hash, extra and content
    checksum (``.json``)."""
    buf = io.BytesIO()
    np.savez(buf, **trace)
    atomic_write(cells / f"{slug(cid)}.npz", buf.getvalue())
    # the checksum is of what a reader gets back: the JSON's values, not NumPy scalars
    stored_rows = json.loads(dumps(rows))
    stored_extra = json.loads(dumps(extra)) if extra else None
    data: dict[str, Any] = {"cell": cid, "cell_hash": chash, "rows": stored_rows}
    if stored_extra:
        data["extra"] = stored_extra
    data["checksum"] = cell_checksum(stored_rows, stored_extra, trace)
    # the JSON is written last: its presence marks a finished cell
    atomic_write(cells / f"{slug(cid)}.json", dumps(data, indent=1))


def check_out_dir(out: Path, chash: str) -> None:
    """Raise ConfigMismatchError if ``out`` holds results of another config than ``chash``."""
    for name in ("config.json", "results.json"):
        p = out / name
        if p.exists():
            try:
                with open(p) as fh:
                    stored = json.load(fh).get("config_hash")
            except (OSError, ValueError):
                stored = None
            if stored != chash:
                raise ConfigMismatchError(
                    f"{str(p)!r} holds results of a different benchmark config (hash {stored} != {chash}); "
                    "use another --out or delete the folder")
    if (out / "results.csv").exists() and not (out / "config.json").exists():
        raise ConfigMismatchError(f"{str(out / 'results.csv')!r} has no stored config to check against; "
                                  "use another --out or delete it")
