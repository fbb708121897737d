"""``qcar benchmark``: every agent on the same seeded roads, metrics per seed, tables and figures.

    qcar benchmark                                   # the quick `default` suite -> results/default
    qcar benchmark --suite paper --seeds 5           # configs/benchmark/paper.yaml
    qcar benchmark --suite my_suite.yaml --agents passive,skyhook_onoff,add --out /tmp/run
    qcar benchmark --suite auto --workers 2          # cells and oracle solves as Ray tasks (docs/distributed.md)
    qcar benchmark --wide                            # terminal tables with every metric

A suite (``configs/benchmark/<name>.yaml`` or any YAML file) holds:

| key          | meaning                                                                                  |
|--------------|------------------------------------------------------------------------------------------|
| `name`       | suite name (default: the file's stem); the default output folder is `results/<name>`    |
| `description`| free text                                                                                |
| `env`        | base `QuarterCarMR-v0` arguments (vehicle, damper, damper_input, episode_seconds = the duration, voltage_lag, ...); `config: auto` starts from `configs/env/auto.yaml` (the other keys override it) |
| `scenarios`  | list of scenario names, or mapping label -> scenario name / road spec / {road, env, skip, step_time}; a scenario's `env` overrides the suite's, and its own `config:` replaces everything the suite's env gave (its keys override that file) |
| `agents`     | list of `name`, `name@damper` or {agent, damper, label, params}                         |
| `baseline`   | the reference row for "% vs" (default `passive`; added first if missing)                 |
| `seeds`, `first_seed` | seeds first_seed .. first_seed + seeds - 1 (one env per seed, batched)          |
| `validation_seeds` | seeds for rows that tune themselves (`passive_best`): {first, count} or a list; default {first: 1000, count: 3} (moved past the reported seeds if they overlap); never a reported seed |
| `gains`      | a gains setting of `configs/agents/controllers.yaml` (`settings: <name>:`, e.g. `auto`) for every row; a row's `params` still win |
| `skip`       | seconds dropped from the metrics (default 0; per scenario overridable)                   |
| `hysteresis` | reference sine of the hysteresis figure {amplitude, frequency}                          |
| `plugins`    | modules imported before the agents are built (they call `register_agent`, e.g. RL rows) |

Rows ``oracle`` (the clairvoyant optimum per seed, replayed open loop) and ``passive_best`` (the
best constant damper on the validation seeds) prepare themselves per cell (``agents/headroom.py``:
``agent.prepare(cfg, seeds, roads, suite=, scenario=)`` before the rollout, ``agent.cell_extra()``
stored with the cell and shown in results.md). With an ``oracle`` row the tables get a
``headroom`` column, (a_w baseline - a_w row) / (a_w baseline - a_w oracle) from the seed means.

A row is (agent, damper): an agent's own damper (``passive`` for the passive row) wins, then
``@damper`` / ``damper:`` of the entry, then the scenario's and the suite's ``env.damper``. The
env observation is the union of the signals the agents read, so every agent runs on the same
env, and ``rollout`` draws every seed's road exactly as ``env.reset(seed=s)`` would: identical
roads for every agent (the CSV's ``road_spec`` column records them).

Output (``--out``, default ``results/<suite>``), every file written atomically: ``results.csv``
(one row per agent x scenario x seed), ``results.md`` (mean ± 95 % t-interval over seeds,
% vs the baseline, best per column in bold), ``results.json`` (resolved config, its hash, the
package version, the summary), figures (``fig_<scenario>.png`` body displacement time
histories, ``improvement.png`` % vs passive, ``hysteresis_<damper>.png``), ``config.json`` and
``cells/`` (one finished agent x scenario cell each: a re-run reuses them). A folder holding
results of a different config (hash) raises instead of being overwritten.

A cell's JSON holds its config hash and a SHA-256 of its content (rows and extra as canonical
JSON, then the trace arrays: :func:`~agents.benchmark.cells.cell_checksum`). A cell that is
unreadable, truncated, edited, without its npz or without one row per seed is reported by path
on stderr (``cells/x.json: damaged (checksum mismatch), recomputing``) and run again, never
reused; cells of the previous version (no checksum) are recomputed the same way, with one line
for the folder. A computed cell with the wrong rows raises, naming it. Ctrl-C ends
``qcar benchmark`` with exit status 130 and the count of saved cells (a re-run resumes).

The terminal tables (printed at the end) show the main columns within 100 characters, with a
legend of their abbreviations, units and symbols; ``--wide`` prints every metric with its % vs
the baseline. The kernels are compiled (or loaded from numba's cache) before the progress bar.

With ``--workers N`` (> 1) or ``--address`` the missing cells run as Ray tasks
(:mod:`~agents.benchmark.parallel`, the ``ray`` extra) with byte-identical results.

Modules: :mod:`~agents.benchmark.suite` (suites, rows, scenarios; ``load_suite``),
:mod:`~agents.benchmark.cell_env` (a cell's env), :mod:`~agents.benchmark.cells` (running and
caching cells, the config hash), :mod:`~agents.benchmark.summary` (statistics, headroom,
overview), :mod:`~agents.benchmark.tables` (CSV, Markdown, terminal) and
:mod:`~agents.benchmark.figures`; this one runs a suite (:func:`run_benchmark`) and holds the CLI.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import controllers as ctl
from ..report import atomic_write, dumps, json_strict
from .cells import (ConfigMismatchError, DamagedCellError, StaleCellError, cell_names, check_out_dir, config_hash,
                    load_cell, rows_problem, run_cell, save_cell, warm_kernels)
from ..distributed import RayMissingError, check_workers, require_ray
from .figures import write_figures
from .parallel import CellFailedError, run_cells_ray
from .suite import SUITE_DIR, Row, Scenario, Suite, load_suite, suite_names
from .summary import MAIN_METRICS, overview, summarize_results, summarize_suite
from .tables import (CSV_COLUMNS, overview_table, public_extras, results_csv, results_markdown, summary_table,
                     terminal_legend, terminal_table)

__all__ = ["SUITE_DIR", "CSV_COLUMNS", "MAIN_METRICS", "Row", "Scenario", "Suite", "BenchmarkResult", "suite_names",
           "load_suite", "run_benchmark", "run_cell", "summarize_results", "summary_table", "overview",
           "overview_table", "add_arguments", "run", "ConfigMismatchError", "DamagedCellError", "CellFailedError",
           "BenchmarkInterrupted"]


class BenchmarkInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_benchmark`: ``saved`` of ``total`` cells are in ``cells`` (a re-run
    resumes from them)."""

    def __init__(self, saved: int, total: int, cells: Path) -> None:
        super().__init__(f"{saved} of {total} cells saved in {cells}")
        self.saved, self.total, self.cells = saved, total, cells


@dataclass
class BenchmarkResult:
    """What :func:`run_benchmark` wrote: the per-seed rows, the summary and the cell counts."""

    suite: Suite
    out_dir: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    config_hash: str
    computed: int
    reused: int
    seconds: float
    #: scenario -> row key -> what the row's agent stored with its cell (oracle and passive_best reports)
    extras: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)


def run_benchmark(suite: Suite, out_dir: str | Path | None = None, *, progress: bool = True, figures: bool = True,
                  echo: Callable[[str], None] | None = print, command: str | None = None, workers: int | None = 1,
                  address: str | None = None, wide: bool = False) -> BenchmarkResult:
    """Run (or resume) a suite into ``out_dir`` (default ``results/<suite>``) and write every output;
    ``echo`` gets the terminal tables (``wide``: every metric) and their legend.

    ``workers`` > 1 or an ``address`` runs the missing cells (and the oracle's per-seed solves) as
    Ray tasks (:func:`~agents.benchmark.parallel.run_cells_ray`) with the same results."""
    from qcar_env import __version__

    workers = check_workers(workers, address)
    if (workers or 1) > 1 or address is not None:
        require_ray("--workers > 1 / --address")
    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else Path("results") / suite.name
    resolved = suite.resolved()
    suite_hash = config_hash(resolved)
    check_out_dir(out, suite_hash)
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "config.json", dumps(json_strict({"config_hash": suite_hash, "version": __version__,
                                                         "config": resolved}), indent=1, allow_nan=False))
    command = command or f"qcar benchmark --suite {suite.name}"
    listed = cell_names(suite, suite_hash)
    work = [(r, sc) for r, sc, *_ in listed]
    names = [(cid, chash, key) for *_, cid, chash, key in listed]  # per cell: id, hash, row key
    rows: list[dict[str, Any]] = []
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {sc.label: {} for sc in suite.scenarios}
    extras: dict[str, dict[str, dict[str, Any]]] = {}
    computed = reused = 0
    done: dict[int, tuple[list[dict[str, Any]], dict[str, np.ndarray], dict[str, Any]]] = {}

    def expect(i: int) -> Callable[[Any], str | None]:
        return lambda got: rows_problem(got, work[i][0].label, work[i][1].label, suite.seeds, CSV_COLUMNS)

    todo = []
    stale: list[StaleCellError] = []
    for i in range(len(work)):
        extra: dict[str, Any] = {}
        try:
            got = load_cell(cells_dir, names[i][0], names[i][1], extra, expect=expect(i), require_checksum=True)
        except StaleCellError as exc:
            stale.append(exc)
            got = None
        except DamagedCellError as exc:
            # never reused: said once, then computed again (and overwritten) like a missing cell
            print(f"{exc}, recomputing", file=sys.stderr)
            got = None
        if got is None:
            todo.append(i)
        else:
            reused += 1
            done[i] = (*got, extra)
    if stale:
        # a folder of the previous version: one line for all its cells
        print(f"{stale[0]}, recomputing" if len(stale) == 1 else
              f"{cells_dir}: {len(stale)} cells without a checksum (written by an older qcar), recomputing",
              file=sys.stderr)
    bar = None

    def store(i: int, got: tuple[list[dict[str, Any]], dict[str, np.ndarray], dict[str, Any]]) -> None:
        nonlocal computed
        problem = expect(i)(got[0])
        if problem:
            raise ValueError(f"cell {names[i][0]}: {problem} (not saved)")
        save_cell(cells_dir, names[i][0], names[i][1], got[0], got[1], extra=got[2])
        computed += 1
        done[i] = got
        if bar is not None:
            bar.set_postfix_str(names[i][0][:40])
            bar.update(1)

    try:
        if todo and address is None:
            # the compiler's minute (on a cold cache) before the bar, not in its rate; local Ray
            # workers then load the kernels from numba's cache
            warm_kernels(suite, [work[i] for i in todo])
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(work), initial=reused, desc=f"benchmark {suite.name}", unit="cell", file=sys.stderr)
        if address is None and (workers or 1) == 1:
            for i in todo:
                r, sc = work[i]
                extra = {}
                # looked up in this module at call time, so that patching agents.benchmark.run_cell takes effect
                cell_rows, trace = run_cell(suite, r, sc, extra=extra)
                store(i, (cell_rows, trace, extra))
        else:
            run_cells_ray(suite, [(suite.rows.index(work[i][0]), suite.scenarios.index(work[i][1])) for i in todo],
                          [names[i][0] for i in todo], lambda k, got: store(todo[k], got),
                          workers=workers, address=address)
    except KeyboardInterrupt as exc:
        raise BenchmarkInterrupted(len(done), len(work), cells_dir) from exc
    finally:
        if bar is not None:
            bar.close()
    for i, (r, sc) in enumerate(work):
        cell_rows, trace, extra = done[i]
        rows.extend(cell_rows)
        traces[sc.label][names[i][2]] = trace
        if extra:
            extras.setdefault(sc.label, {})[names[i][2]] = extra
    summary = summarize_suite(suite, rows)
    # outputs
    atomic_write(out / "results.csv", results_csv(rows))
    atomic_write(out / "results.md", results_markdown(suite, summary, suite_hash, command, extras))
    seconds = time.perf_counter() - t_start
    atomic_write(out / "results.json", dumps(json_strict({
        "config_hash": suite_hash, "version": __version__, "suite_source": suite.source, "command": command,
        "config": resolved, "seconds": seconds, "cells_computed": computed, "cells_reused": reused,
        "summary": summary, "overview": overview(summary, suite.baseline), "extras": public_extras(extras)}),
        indent=1, allow_nan=False))
    if figures:
        write_figures(suite, summary, traces, out)
    seconds = time.perf_counter() - t_start
    if echo is not None:
        tables = [terminal_table(summary, sc.label, wide=wide) for sc in suite.scenarios]
        for sc, table in zip(suite.scenarios, tables):
            echo(f"\n== {suite.name} / {sc.label}  (mean over {len(suite.seeds)} seeds)")
            echo(table)
        echo("\n" + terminal_legend(tables, suite.baseline, wide=wide))
        echo(f"\n{len(work)} cells ({computed} run, {reused} reused) in {seconds:.1f} s -> {out}/results.md")
    return BenchmarkResult(suite, out, rows, summary, suite_hash, computed, reused, seconds, extras)


# --------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``qcar benchmark``."""
    parser.add_argument("--suite", default="default",
                        help=f"suite name in configs/benchmark ({', '.join(suite_names())}) or a YAML file "
                             "(default: default)")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default: the suite's)")
    parser.add_argument("--first-seed", type=int, default=None, help="first seed (default: the suite's, usually 0)")
    parser.add_argument("--out", default=None, help="output folder (default: results/<suite>)")
    parser.add_argument("--agents", default=None,
                        help="comma-separated agents, e.g. passive,skyhook_onoff,fixed_5v@bingham "
                             f"(default: the suite's); registered: {', '.join(ctl.agent_names())}")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--wide", action="store_true",
                        help="the terminal tables with every metric (default: the main columns, within 100 columns)")
    parser.add_argument("--workers", type=int, default=None,
                        help="cells (and oracle solves) run as Ray tasks on N CPUs; > 1 without --address starts "
                             "an embedded local Ray for the command (default: 1, no Ray; needs the ray extra)")
    parser.add_argument("--address", default=None,
                        help="join a running Ray cluster (`ray start --head`): 'auto', 'host:port' or "
                             "'ray://host:port'; the cells then use the cluster's CPUs (docs/distributed.md)")


def run(args: argparse.Namespace) -> int:
    """``qcar benchmark``: run the suite the options give; the command line is recorded with the results."""
    suite = load_suite(args.suite, seeds=args.seeds, first_seed=args.first_seed, agents=args.agents)
    parts = ["qcar benchmark", f"--suite {args.suite}"]
    if args.seeds is not None:
        parts.append(f"--seeds {args.seeds}")
    if args.first_seed is not None:
        parts.append(f"--first-seed {args.first_seed}")
    if args.agents:
        parts.append(f"--agents {args.agents}")
    if args.out:
        parts.append(f"--out {args.out}")
    try:
        run_benchmark(suite, args.out, progress=not args.no_progress, figures=not args.no_figures,
                      command=" ".join(parts), workers=args.workers, address=args.address, wide=args.wide)
    except (CellFailedError, RayMissingError) as exc:
        print(f"qcar benchmark: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        # finished cells are on disk; a traceback would hide that
        said = (f"{exc.saved} of {exc.total} cells saved in {exc.cells}" if isinstance(exc, BenchmarkInterrupted)
                else "the finished cells are kept")
        print(f"\nqcar benchmark: interrupted; {said}; the same command resumes from them", file=sys.stderr)
        return 130
    return 0
