"""What the road preview costs (not a test): QuarterCarMRAutoPreview-v0 against QuarterCarMRAuto-v0
(the same env without preview) and CartPole-v1, in interleaved rounds of the same run.

    python benchmarks/preview_speed.py            # single env, vector env at N = 64 and 4096
    python benchmarks/preview_speed.py --rounds 5
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import qcar_env  # noqa: F401  (registers the envs)


def _single(env_id: str, steps: int) -> float:
    env = gym.make(env_id, info_keys=()) if env_id != "CartPole-v1" else gym.make(env_id)
    env.reset(seed=0)
    a = np.array([2.5], np.float32) if env_id != "CartPole-v1" else 1
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def _vector(env_id: str, n: int, steps: int) -> float:
    venv = gym.make_vec(env_id, num_envs=n, info_keys=())
    venv.reset(seed=0)
    a = np.full((n, 1), 2.5)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(a)
    return n * steps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=20_000)
    args = p.parse_args()
    ids = ("QuarterCarMRAuto-v0", "QuarterCarMRAutoPreview-v0")
    for env_id in ids:  # compile and warm up
        _single(env_id, 500)
        _vector(env_id, 64, 50)
    rows: dict[str, list[float]] = {}
    for _ in range(args.rounds):
        rows.setdefault("CartPole-v1 single", []).append(_single("CartPole-v1", args.steps))
        for env_id in ids:
            rows.setdefault(f"{env_id} single", []).append(_single(env_id, args.steps))
            rows.setdefault(f"{env_id} N=64", []).append(_vector(env_id, 64, args.steps // 20))
            rows.setdefault(f"{env_id} N=4096", []).append(_vector(env_id, 4096, 40))
    med = {k: float(np.median(v)) for k, v in rows.items()}
    print(f"{'case':42s} {'steps/s':>12s}  ratio")
    print(f"{'CartPole-v1 single (reference)':42s} {med['CartPole-v1 single']:12.0f}")
    for case in ("single", "N=64", "N=4096"):
        base = med[f"{ids[0]} {case}"]
        for env_id in ids:
            v = med[f"{env_id} {case}"]
            ref = f"{v / med['CartPole-v1 single']:.2f}x CartPole-v1" if case == "single" else ""
            print(f"{env_id + ' ' + case:42s} {v:12.0f}  {v / base:.3f}x without preview  {ref}")


if __name__ == "__main__":
    main()
