"""Where the step kernel's time goes: CPU time per env-step of each phase of a block step
(docs/architecture.md, "How a step runs"), per road and per damper, serial, one core.

    python benchmarks/kernel_phases.py            # N = 4096, default env and a few variants
    python benchmarks/kernel_phases.py --n 512

Phases: ``begin`` (per-env setup, filter draws, road buffer), ``integrate`` (the SIMD sub-steps
and end-of-step signals; also given per sub-step), ``end`` (per-env results: state, signals,
reward, observation). Each phase is called from Python once per block of kernel.BLOCK envs, as
the compiled step calls it, and timed with process_time over 25 repetitions after 5 warm-ups.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from qcar_env import kernel as K
from qcar_env.kernel import blocks
from qcar_env.vector_env import QuarterCarMRVectorEnv

def phases(n: int, reps: int = 25, **kwargs) -> tuple[float, float, float, int]:
    """(begin, integrate, end) ns per env-step and n_sub for an env built with ``kwargs``."""
    env = QuarterCarMRVectorEnv(num_envs=n, **kwargs)
    env.reset(seed=0)
    b = env.batch
    B = K.BLOCK
    n_sub = env.config.n_substeps
    h = env.config.sim_dt
    block_list = [(q * B, min(B, n - q * B)) for q in range((n + B - 1) // B)]
    scratch = [blocks.scratch(n_sub) for _ in block_list]
    integrate = K.integrator(b.variant, b.lean, b.uniform, b.wk)  # the env's own loop
    acts = np.random.default_rng(0).uniform(0, env.config.voltage_max, n)
    arrays = blocks.BatchArrays(b.W, b.C, acts, b.obs, b.sig, b.out, b.final_obs, b.final_sig)
    total = np.zeros(3)
    for rep in range(reps + 5):
        t0 = time.process_time()
        for (b0, nb), sc in zip(block_list, scratch):
            blocks.begin_block(b.W, b.C, acts, b0, nb, sc)
        t1 = time.process_time()
        for (b0, nb), sc in zip(block_list, scratch):
            integrate(sc.X, sc.RB, nb, 0, n_sub, n_sub, h, b.C)
        t2 = time.process_time()
        for (b0, nb), sc in zip(block_list, scratch):
            blocks.end_block(arrays, b0, nb, sc.X, sc.OB)
        t3 = time.process_time()
        if rep >= 5:
            total += (t1 - t0, t2 - t1, t3 - t2)
    begin, integ, end = total / (reps * n) * 1e9
    return begin, integ, end, n_sub


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=4096, help="envs (default 4096)")
    args = ap.parse_args()
    cases = [("default (Bouc-Wen n = 2, road mixture)", {}), ("flat road", {"road": "flat"}),
             ("iso_C (filtered noise)", {"road": "iso_C"}), ("paper_sine_2.1", {"road": "paper_sine_2.1"}),
             ("paper_sine_noise", {"road": "paper_sine_noise"}), ("passive, flat", {"damper": "passive", "road": "flat"}),
             ("dahl, flat", {"damper": "dahl", "road": "flat"}), ("bingham (tanh), flat", {"damper": "bingham", "road": "flat"}),
             ("lugre (exp), flat", {"damper": "lugre", "road": "flat"}),
             ("spencer (tanh/atanh), flat", {"damper": "spencer", "road": "flat"}),
             ("bouc_wen with n = 1.5 (power), flat", {"damper": {"model": "bouc_wen", "n": 1.5}, "road": "flat"})]
    print(f"N = {args.n}, serial, ns of CPU time per env-step (integrate also per sub-step)")
    print("| case | begin | integrate | per sub-step | end | total |")
    print("|---|---|---|---|---|---|")
    for name, kw in cases:
        begin, integ, end, n_sub = phases(args.n, **kw)
        print(f"| {name} | {begin:.0f} | {integ:.0f} | {integ / n_sub:.1f} | {end:.0f} | {begin + integ + end:.0f} |")


if __name__ == "__main__":
    main()
