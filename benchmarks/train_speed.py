"""Training speed of ``qcar train``: env steps/s and learner steps/s, separately (not a test).

For each algorithm the script times (1) the training env alone (the SB3 adapter over the native
vector env, VecMonitor and VecNormalize, random actions) and (2) the algorithm's ``learn`` on it
with the shipped hyperparameters; the learner's own rate is the steps over the time that (2)
spends outside the env. The same two figures for PPO on CartPole-v1 (SB3's DummyVecEnv of
gymnasium's env, SB3's default hyperparameters) are the reference measured in the same run.

    python benchmarks/train_speed.py                 # PPO and SAC on QuarterCarMRAuto-v0
    python benchmarks/train_speed.py --env QuarterCarMRAutoPreview-v0 --ppo-steps 200000
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _env_rate(venv, steps: int) -> float:
    rng = np.random.default_rng(0)
    venv.reset()
    n = venv.num_envs
    t0 = time.perf_counter()
    for _ in range(steps // n):
        venv.step(rng.uniform(-1, 1, size=(n,) + venv.action_space.shape).astype(np.float32))
    return (steps // n) * n / (time.perf_counter() - t0)


def measure(algo: str, env_id: str, steps: int) -> dict[str, float]:
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.rl import algo_class
    from agents.train import load_hyperparams, split_hyperparams, training_env

    hp, run = split_hyperparams(load_hyperparams(algo, env_id))
    if "learning_starts" in hp:
        hp["learning_starts"] = 0  # off-policy: learn from the first step of the timed run

    def make():
        return VecNormalize(training_env(env_id, run["n_envs"], run), gamma=hp.get("gamma", 0.99))

    env_rate = _env_rate(make(), min(steps, 200_000))
    model = algo_class(algo)(env=make(), device="cpu", seed=0, **hp)
    model.learn(min(steps // 10, 20_000))  # warm-up: compiled kernels, torch
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    total = time.perf_counter() - t0
    learner = total - steps / env_rate
    return {"env": env_rate, "total": steps / total, "learner": steps / max(learner, 1e-9), "n_envs": run["n_envs"]}


def cartpole(steps: int) -> dict[str, float]:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(lambda: gym.make("CartPole-v1"), n_envs=64)
    rng = np.random.default_rng(0)
    venv.reset()
    t0 = time.perf_counter()
    for _ in range(min(steps, 200_000) // 64):
        venv.step(rng.integers(0, 2, size=64))
    env_rate = (min(steps, 200_000) // 64) * 64 / (time.perf_counter() - t0)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=2048, device="cpu", seed=0)
    model.learn(20_000)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    total = time.perf_counter() - t0
    return {"env": env_rate, "total": steps / total, "learner": steps / max(total - steps / env_rate, 1e-9), "n_envs": 64}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="QuarterCarMRAuto-v0")
    p.add_argument("--ppo-steps", type=int, default=500_000)
    p.add_argument("--sac-steps", type=int, default=20_000)
    args = p.parse_args()
    import torch

    print(f"torch threads {torch.get_num_threads()}; env {args.env}")
    ref = cartpole(args.ppo_steps)
    print(f"{'run':32s} {'n_envs':>6s} {'env steps/s':>12s} {'learner steps/s':>16s} {'training steps/s':>17s}")
    print(f"{'ppo CartPole-v1 (reference)':32s} {ref['n_envs']:6d} {ref['env']:12.0f} {ref['learner']:16.0f} {ref['total']:17.0f}")
    for algo, steps in (("ppo", args.ppo_steps), ("sac", args.sac_steps)):
        try:
            r = measure(algo, args.env, steps)
        except ValueError as exc:
            print(f"{algo}: {exc}")
            continue
        print(f"{algo + ' ' + args.env:32s} {r['n_envs']:6d} {r['env']:12.0f} {r['learner']:16.0f} {r['total']:17.0f}"
              f"   (training {r['total'] / ref['total']:.2f}x the CartPole reference's)")


if __name__ == "__main__":
    main()
