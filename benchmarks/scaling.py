"""Wall time of ``qcar benchmark`` at 1 and 2 workers (embedded Ray), and Ray's own overheads.

    python benchmarks/scaling.py                      # suite default and the oracle rows
    python benchmarks/scaling.py --skip-default       # the oracle rows only
    python benchmarks/scaling.py --workers 4          # compare 1 against 4 workers

Prints, for suite ``default`` and for a suite of oracle rows (the auto env, ISO 8608 B and C,
solves bounded by iterations, not time, so both runs do the same work), the wall time at 1
worker (no Ray) and at N workers (the command's embedded Ray started and stopped inside the
timing; also without that fixed cost), the speed-up and whether the two CSVs are identical;
first Ray's start-up (``ray.init``, first task, ``ray.shutdown``) and per-task overhead (1000
empty tasks). Numba kernels are
compiled (or loaded) before the timings. Results: docs/distributed.md.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from agents import benchmark as bm

ISO = {"kind": "iso8608", "speed": 20.0}


def oracle_suite(seeds: int, maxiter: int, episode: float) -> dict[str, Any]:
    """The oracle rows: passive and oracle on the auto env, two ISO roads, iteration-bounded solves."""
    return {"name": "scaling_oracle", "env": {"config": "auto", "episode_seconds": episode}, "seeds": seeds,
            "scenarios": {"iso_B": {"road": {**ISO, "class": "B"}}, "iso_C": {"road": {**ISO, "class": "C"}}},
            "agents": ["passive", {"agent": "oracle",
                                   "params": {"starts": ["mid"], "maxiter": maxiter, "time_limit": None}}]}


def timed(suite: Any, out: Path, workers: int) -> float:
    t = time.perf_counter()
    bm.run_benchmark(bm.load_suite(suite), out, progress=False, figures=False, echo=None, workers=workers)
    return time.perf_counter() - t


def compare(name: str, suite: Any, workers: int, root: Path, ray_fixed: float) -> None:
    t1 = timed(suite, root / f"{name}_1", 1)
    tn = timed(suite, root / f"{name}_{workers}", workers)
    csv = [(root / f"{name}_{w}" / "results.csv").read_bytes() for w in (1, workers)]
    same = csv[0] == csv[1]
    print(f"{name:>8}: 1 worker {t1:6.1f} s, {workers} workers {tn:6.1f} s with Ray's start and stop "
          f"({t1 / tn:.2f}x), {tn - ray_fixed:6.1f} s without ({t1 / (tn - ray_fixed):.2f}x); CSVs identical: {same}"
          f"   [load {os.getloadavg()[0]:.1f}]", flush=True)


def ray_overheads(workers: int, tasks: int = 1000) -> float:
    """Print Ray's start-up and per-task costs; returns init + shutdown [s]."""
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    t1 = time.perf_counter()

    @ray.remote
    def noop(x: int) -> int:
        return x

    ray.get([noop.remote(i) for i in range(workers)])
    t2 = time.perf_counter()
    ray.get([noop.remote(i) for i in range(tasks)])
    t3 = time.perf_counter()
    ray.get([noop.remote(i) for i in range(tasks)])
    t4 = time.perf_counter()
    seq = time.perf_counter()
    for i in range(200):
        ray.get(noop.remote(i))
    seq = (time.perf_counter() - seq) / 200
    ray.shutdown()
    t5 = time.perf_counter()
    print(f"ray: init {t1 - t0:.2f} s, first {workers} tasks (worker start) {t2 - t1:.2f} s, shutdown "
          f"{t5 - t4 - 200 * seq:.2f} s; per task {(t4 - t3) / tasks * 1e3:.2f} ms in a batch of {tasks} "
          f"({(t3 - t2) / tasks * 1e3:.2f} ms the first batch), {seq * 1e3:.2f} ms submit-and-wait one at a time",
          flush=True)
    return (t1 - t0) + (t5 - t4 - 200 * seq)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--skip-default", action="store_true", help="only the oracle rows and the overheads")
    p.add_argument("--oracle-seeds", type=int, default=4)
    p.add_argument("--oracle-maxiter", type=int, default=150)
    p.add_argument("--oracle-episode", type=float, default=5.0, help="episode length [s] of the oracle rows")
    args = p.parse_args()
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        # compile (or load) the kernels first: short runs of both suites
        timed(oracle_suite(1, 2, 0.5), root / "warm_o", 1)
        warm = {"name": "warm", "env": {"episode_seconds": 1.5}, "seeds": 1, "scenarios": ["paper_step"],
                "agents": [r.agent for r in bm.load_suite("default").rows]}
        timed(warm, root / "warm_d", 1)
        fixed = ray_overheads(args.workers)
        if not args.skip_default:
            compare("default", "default", args.workers, root, fixed)
        compare("oracle", oracle_suite(args.oracle_seeds, args.oracle_maxiter, args.oracle_episode), args.workers,
                root, fixed)


if __name__ == "__main__":
    main()
