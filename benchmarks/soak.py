#!/usr/bin/env python
"""Soak test: 10^7 vector-env steps per registered env id, counting what must never happen.

    python benchmarks/soak.py                     # 10^7 steps per id, N = 1024 envs (minutes on 2 cores)
    python benchmarks/soak.py --steps 1e6 --ids QuarterCarMR-v0 --json soak.json

Each id runs in a fresh interpreter: ``gym.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` with its default arguments (default info keys, autoreset
NEXT_STEP), reset with one seed, then stepped with seeded random voltages: uniform over the action
space, and in one step of four every env at a bound (0 V or v_max), the actions that drive the
dampers hardest. Counted over all env steps:

- non-finite observation entries and rewards (must be 0),
- terminations with ``info["error"]`` (a diverging integration) and without it (must be 0: a
  time limit is a truncation),
- truncations (finished episodes).

Memory: the process's RSS (``/proc/self/statm``) after the first 20 % of the steps (kernels
compiled, buffers allocated, the first autoresets done: two 1000-step episodes at the defaults)
and at 20 evenly spaced points after; the drift is the last minus the
first of those, and the slope is a least-squares fit over them (KiB per 10^6 steps). A leak of one
object per episode or per step shows there; allocator noise stays within a few MiB.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_bytes() -> int:
    """This process's resident set size."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * PAGE


def soak(env_id: str, steps: int, num_envs: int, seed: int) -> dict:
    """Step ``env_id``'s native vector env for ``steps`` env steps (rounded up to whole vector
    steps) and return the counts, the RSS samples and the rate."""
    import gymnasium as gym

    import qcar_env  # noqa: F401  (registers the ids)

    env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    space = env.single_action_space
    low = np.broadcast_to(space.low, (num_envs,) + space.shape)
    high = np.broadcast_to(space.high, (num_envs,) + space.shape)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    n_calls = -(-steps // num_envs)
    warm = max(1, n_calls // 5)
    marks = set(np.linspace(warm, n_calls, 21).astype(int).tolist())
    counts = {"nonfinite_obs": int(np.count_nonzero(~np.isfinite(obs))), "nonfinite_reward": 0,
              "terminated_error": 0, "terminated_no_error": 0, "truncated": 0}
    samples: list[tuple[int, int]] = []
    t0 = time.perf_counter()
    for k in range(1, n_calls + 1):
        if k % 4 == 0:
            action = np.where(rng.random((num_envs, 1)) < 0.5, low, high).astype(space.dtype)
        else:
            action = rng.uniform(low, high).astype(space.dtype)
        obs, reward, terminated, truncated, info = env.step(action)
        counts["nonfinite_obs"] += int(np.count_nonzero(~np.isfinite(obs)))
        counts["nonfinite_reward"] += int(np.count_nonzero(~np.isfinite(reward)))
        if terminated.any():
            has_error = info.get("_error", np.zeros(num_envs, dtype=bool))
            counts["terminated_error"] += int(np.count_nonzero(terminated & has_error))
            counts["terminated_no_error"] += int(np.count_nonzero(terminated & ~has_error))
        counts["truncated"] += int(np.count_nonzero(truncated))
        if k in marks:
            samples.append((k * num_envs, rss_bytes()))
    seconds = time.perf_counter() - t0
    env.close()
    x = np.array([s for s, _ in samples], dtype=float)
    y = np.array([r for _, r in samples], dtype=float)
    slope = float(np.polyfit(x / 1e6, y / 1024, 1)[0]) if len(samples) > 1 else 0.0
    return {"id": env_id, "num_envs": num_envs, "env_steps": n_calls * num_envs, "seconds": seconds,
            "steps_per_s": n_calls * num_envs / seconds, **counts,
            "rss_warm_mib": y[0] / 2**20, "rss_end_mib": y[-1] / 2**20, "rss_max_mib": y.max() / 2**20,
            "rss_drift_mib": (y[-1] - y[0]) / 2**20, "rss_slope_kib_per_1e6_steps": slope,
            "rss_samples": samples}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=float, default=1e7, help="env steps per id (default 1e7)")
    p.add_argument("--num-envs", type=int, default=1024, help="envs of the vector env (default 1024)")
    p.add_argument("--ids", default=None, help="comma-separated env ids (default: every registered qcar id)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None, help="write the results here")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    steps = int(args.steps)
    if args.child:
        print(json.dumps(soak(args.child, steps, args.num_envs, args.seed)))
        return 0
    import qcar_env

    ids = args.ids.split(",") if args.ids else list(qcar_env.ENV_IDS)
    print(f"soak: {steps:.3g} env steps per id, N = {args.num_envs}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}")
    header = (f"{'id':28s} {'steps':>9s} {'M st/s':>7s} {'nonfin':>6s} {'err':>5s} {'term?':>5s} "
              f"{'trunc':>6s} {'RSS MiB':>8s} {'drift':>6s} {'KiB/1e6':>8s}")
    print(header)
    results, bad = [], False
    for env_id in ids:
        cmd = [sys.executable, __file__, "--child", env_id, "--steps", str(steps), "--num-envs",
               str(args.num_envs), "--seed", str(args.seed)]
        r = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1])
        results.append(r)
        nonfinite = r["nonfinite_obs"] + r["nonfinite_reward"]
        bad |= nonfinite > 0 or r["terminated_no_error"] > 0
        print(f"{env_id:28s} {r['env_steps']:9.3g} {r['steps_per_s'] / 1e6:7.2f} {nonfinite:6d} "
              f"{r['terminated_error']:5d} {r['terminated_no_error']:5d} {r['truncated']:6d} "
              f"{r['rss_end_mib']:8.1f} {r['rss_drift_mib']:6.1f} {r['rss_slope_kib_per_1e6_steps']:8.1f}")
    print("nonfin: non-finite observation entries + rewards; err: terminations with info['error']; "
          "term?: terminations without one; drift: RSS change after warm-up")
    if args.json:
        Path(args.json).write_text(json.dumps({"steps": steps, "num_envs": args.num_envs, "results": results},
                                              indent=1))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
