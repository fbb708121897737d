"""Speed of the clairvoyant optimum (``qcar_env.oracle``): one 10 s episode of
QuarterCarMRAuto-v0 on ISO 8608 class C at 72 km/h, solved from two starts.

    python benchmarks/oracle_speed.py [--seed 0] [--time-limit 25] [--parallel]

Prints the cost of one batched evaluation (the objective and its 1000 forward differences:
1001 rollouts of 1000 control steps), the solve's wall time, its a_w against the passive
suspension's, and the per-start convergence. Target: the whole solve in <= 60 s on a 2-core
machine (docs/performance.md).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from qcar_env import oracle
from qcar_env.config import EnvConfig

ROAD = {"kind": "iso8608", "class": "C", "speed": 20.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=25.0, help="seconds per start")
    ap.add_argument("--parallel", action="store_true", help="the parallel kernel for the rollouts")
    args = ap.parse_args()
    cfg = EnvConfig.from_dict(config="auto")
    ev = oracle.Evaluator(cfg, args.seed, ROAD, parallel=args.parallel)
    U = np.full((ev.steps + 1, ev.steps), 2.0)
    ev(U[:2])  # compile
    ev(U)
    t0 = time.perf_counter()
    reps = 3
    for _ in range(reps):
        ev(U)
    t_eval = (time.perf_counter() - t0) / reps
    print(f"one gradient evaluation: {ev.steps + 1} rollouts x {ev.steps} steps in {t_eval:.3f} s "
          f"({t_eval / ((ev.steps + 1) * ev.steps) * 1e9:.0f} ns per env-step, "
          f"{'parallel' if args.parallel else 'serial'} kernel)")
    aw_p, tl_p = oracle.passive_tyre_load(cfg, args.seed, ROAD)
    t0 = time.perf_counter()
    res = oracle.solve(cfg, args.seed, ROAD, starts=("zero", "mid"), time_limit=args.time_limit,
                       parallel=args.parallel)
    wall = time.perf_counter() - t0
    print(f"solve: {wall:.1f} s (target <= 60 s); a_w {res.a_w:.4f} m/s^2 = {res.a_w / aw_p:.3f}x passive "
          f"({aw_p:.4f}); tyre load {res.tyre_load:.4f} = {res.tyre_load / tl_p:.3f}x passive (limit 1.1x)")
    for s in res.starts:
        print(f"  start {s['start']:5s}: a_w {s['a_w']:.4f}  tyre {s['tyre_load'] / tl_p:.3f}x  "
              f"{s['iterations']} iterations, {s['evaluations']} evaluations, {s['seconds']:.1f} s: {s['message']}")


if __name__ == "__main__":
    main()
