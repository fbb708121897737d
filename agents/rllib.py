"""RLlib (new API stack) on the qcar envs: env runners built on the native vector env.

    python -m agents.rllib --env QuarterCarMRAuto-v0 --iterations 20 --env-runners 2 --num-envs 32

:func:`register_envs` registers every id of ``qcar_env.ENV_IDS`` with RLlib (``ray.tune``'s
registry) under the same name; the creator returns ``gym.make_vec(id, num_envs=n,
vectorization_mode="vector_entry_point")``, the compiled batch env, so an env runner steps its
``num_envs_per_env_runner`` envs in one kernel call instead of holding n single-env copies.
:func:`ppo_config` is a PPO config set up for that (``gym_env_vectorize_mode`` =
``VECTOR_ENTRY_POINT``). The creator imports ``qcar_env`` itself, so the env runners (Ray
workers) need no import hook. Needs the ``rllib`` extra (docs/distributed.md).
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Mapping

__all__ = ["register_envs", "make_vector_env", "ppo_config", "train_ppo", "main"]


def make_vector_env(env_id: str, env_config: Mapping[str, Any]) -> Any:
    """The native vector env of ``env_id``; ``env_config`` holds RLlib's ``num_envs`` and the env's
    own arguments (``gym.make`` keywords of ``QuarterCarMR-v0``)."""
    import gymnasium as gym

    import qcar_env

    if env_id not in qcar_env.ENV_IDS:
        raise ValueError(f"unknown qcar env {env_id!r}; valid: {list(qcar_env.ENV_IDS)}")
    kwargs = dict(env_config)
    n = int(kwargs.pop("num_envs", 1))
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


class _Creator:
    """A picklable RLlib env creator for one id."""

    def __init__(self, env_id: str) -> None:
        self.env_id = env_id

    def __call__(self, env_config: Mapping[str, Any]) -> Any:
        return make_vector_env(self.env_id, env_config)


def register_envs() -> list[str]:
    """Register the qcar env ids with RLlib (same names); returns them."""
    from ray.tune.registry import register_env

    import qcar_env

    for env_id in qcar_env.ENV_IDS:
        register_env(env_id, _Creator(env_id))
    return list(qcar_env.ENV_IDS)


def ppo_config(env_id: str = "QuarterCarMR-v0", *, env_config: Mapping[str, Any] | None = None,
               num_env_runners: int = 1, num_envs: int = 16, rollout_length: int = 128,
               minibatch_size: int = 256, num_epochs: int = 5, lr: float = 3e-4, seed: int = 0) -> Any:
    """A PPO config (new API stack) whose env runners each step one native vector env of
    ``num_envs`` envs; one training batch is ``num_env_runners x num_envs x rollout_length`` steps
    (at least one runner's worth where the driver samples, ``num_env_runners=0``)."""
    import gymnasium as gym
    from ray.rllib.algorithms.ppo import PPOConfig

    register_envs()
    runners = max(1, int(num_env_runners))
    return (PPOConfig()
            .environment(env_id, env_config=dict(env_config or {}))
            .env_runners(num_env_runners=int(num_env_runners), num_envs_per_env_runner=int(num_envs),
                         gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT,
                         rollout_fragment_length=int(rollout_length))
            .training(train_batch_size_per_learner=runners * int(num_envs) * int(rollout_length),
                      minibatch_size=int(minibatch_size), num_epochs=int(num_epochs), lr=float(lr))
            .debugging(seed=int(seed)))


def train_ppo(config: Any, iterations: int, echo: Any = print) -> list[float]:
    """Build the algorithm, train ``iterations`` iterations, stop it; the mean episode return of
    each iteration (nan where no episode finished)."""
    algo = config.build_algo()
    returns = []
    try:
        for i in range(int(iterations)):
            res = algo.train()
            ret = res.get("env_runners", {}).get("episode_return_mean")
            returns.append(float("nan") if ret is None else float(ret))
            if echo is not None:
                echo(f"iteration {i + 1}: mean episode return {returns[-1]:.2f}, "
                     f"env steps {res.get('num_env_steps_sampled_lifetime', 'n/a')}")
    finally:
        algo.stop()
    return returns


def main(argv: list[str] | None = None) -> int:
    """The example: PPO on a qcar env for a few iterations, in an embedded Ray."""
    import qcar_env

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="QuarterCarMR-v0", choices=list(qcar_env.ENV_IDS))
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--env-runners", type=int, default=1)
    p.add_argument("--num-envs", type=int, default=16, help="envs of each runner's vector env")
    p.add_argument("--episode-seconds", type=float, default=None, help="shorter episodes (default: the env's)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    import ray

    env_config: dict[str, Any] = {"normalized_action": True}
    if args.episode_seconds is not None:
        env_config["episode_seconds"] = args.episode_seconds
    ray.init(num_cpus=max(2, args.env_runners + 1), include_dashboard=False, log_to_driver=False)
    try:
        rets = train_ppo(ppo_config(args.env, env_config=env_config, num_env_runners=args.env_runners,
                                    num_envs=args.num_envs, seed=args.seed), args.iterations)
    finally:
        ray.shutdown()
    done = [r for r in rets if math.isfinite(r)]
    if done:
        print(f"mean episode return: first {done[0]:.2f}, last {done[-1]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
