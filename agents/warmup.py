"""``qcar warmup``: compile (or load from numba's cache) the simulation kernels ahead of use.

    qcar warmup                          # every registered env id: env, vector env, SB3 adapter; the default suite
    qcar warmup --ids QuarterCarMR-v0    # those env ids only
    qcar warmup --all                    # also the parallel step, every road scenario, every damper model

A kernel is compiled per damper specialisation, full or lean loop, uniform or randomised
parameters, with or without the W_k filter, serial, parallel or single env
(``qcar_env.kernel.steppers``). Each group runs what uses them for one step, so it compiles
exactly those; on a warm cache it only loads them. Prints each group with its seconds and the total.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Callable

import numpy as np

__all__ = ["groups", "damper_specs", "add_arguments", "run"]


def _env(env_id: str, **kwargs: Any) -> None:
    import gymnasium as gym

    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
    env.close()


def _vector(env_id: str, num_envs: int = 2, **kwargs: Any) -> None:
    import gymnasium as gym

    venv = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    venv.reset(seed=0)
    venv.step(np.zeros(venv.action_space.shape, dtype=venv.action_space.dtype))
    venv.close()


def _sb3(env_id: str) -> None:
    import gymnasium as gym

    from qcar_env.sb3 import SB3VecEnv

    venv = SB3VecEnv(gym.make_vec(env_id, num_envs=2))
    venv.reset()
    venv.step(np.zeros((2, *venv.action_space.shape), dtype=venv.action_space.dtype))
    venv.close()


def _suite(name: str) -> None:
    from .benchmark import load_suite
    from .benchmark.cells import warm_kernels

    suite = load_suite(name)
    warm_kernels(suite, [(r, sc) for sc in suite.scenarios for r in suite.rows])


def _roads() -> None:
    """One control step on each named road scenario (``roads.spec.SCENARIOS``): their drawing code."""
    from qcar_env.config import EnvConfig
    from qcar_env.roads.spec import SCENARIOS
    from qcar_env.simulation import rollout

    cfg = EnvConfig.from_dict({})
    for name in SCENARIOS:
        rollout(cfg, None, [0], roads=[name], duration=cfg.control_dt)


def damper_specs() -> list[tuple[str, dict[str, Any]]]:
    """(label, damper spec) of every damper model with its default parameters, and with each
    specialised parameter on the other side of its special value (``dampers.registry``)."""
    from dataclasses import asdict

    from qcar_env.dampers import make_damper
    from qcar_env.dampers.registry import MODELS

    out = []
    for m in MODELS:
        out.append((m.name, {"model": m.name}))
        default = asdict(make_damper(m.name))
        for name, value in m.specialisations:
            other = value + 1.0 if default.get(name) == value else value
            out.append((f"{m.name} {name}={other:g}", {"model": m.name, name: other}))
    return out


def groups(ids: list[str] | None = None, everything: bool = False) -> list[tuple[str, Callable[[], None]]]:
    """(label, run) of the warm-up groups: per env id (default: every registered one) its env,
    vector env and SB3 adapter, then (without ``ids``) the default benchmark suite; with
    ``everything`` also the parallel vector env per id, every named road scenario and every damper
    model's env and vector env."""
    from qcar_env import ENV_IDS
    from qcar_env.vector_env import PARALLEL_MIN_ENVS

    chosen = list(ENV_IDS) if not ids else list(ids)
    unknown = [i for i in chosen if i not in ENV_IDS]
    if unknown:
        raise ValueError(f"--ids: unknown env id(s) {unknown}; valid: {list(ENV_IDS)}")
    out: list[tuple[str, Callable[[], None]]] = []
    for env_id in chosen:
        out += [(f"{env_id}: env", lambda e=env_id: _env(e)),
                (f"{env_id}: vector env", lambda e=env_id: _vector(e)),
                (f"{env_id}: SB3 adapter", lambda e=env_id: _sb3(e))]
        if everything:
            out.append((f"{env_id}: parallel vector env",
                        lambda e=env_id: _vector(e, PARALLEL_MIN_ENVS, parallel=True)))
    if not ids or everything:
        out.append(("benchmark suite default", lambda: _suite("default")))
    if everything:
        out.append(("road scenarios", _roads))
        for label, damper in damper_specs():
            out += [(f"damper {label}: env", lambda d=damper: _env("QuarterCarMR-v0", damper=d)),
                    (f"damper {label}: vector env", lambda d=damper: _vector("QuarterCarMR-v0", damper=d))]
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``qcar warmup``."""
    parser.add_argument("--ids", default=None,
                        help="comma-separated env ids to warm up (default: every registered one and the default "
                             "benchmark suite)")
    parser.add_argument("--all", dest="everything", action="store_true",
                        help="also the parallel vector env, every named road scenario and every damper model and "
                             "specialisation (slow on a cold cache)")


def run(args: argparse.Namespace) -> int:
    """``qcar warmup``: run the groups in turn, printing each one's seconds and the total."""
    from qcar_env import _notice

    ids = [s.strip() for s in args.ids.split(",") if s.strip()] if args.ids else None
    todo = groups(ids, args.everything)
    _notice.silence()  # this command says what it does itself
    print(f"qcar warmup: {len(todo)} groups (on a cold cache numba compiles each kernel once, minutes in all on "
          "two cores; a warm cache loads them in seconds)", flush=True)
    t_all = time.perf_counter()
    for label, fn in todo:
        t0 = time.perf_counter()
        fn()
        print(f"  {label:<44} {time.perf_counter() - t0:7.1f} s", flush=True)
    print(f"qcar warmup: done in {time.perf_counter() - t_all:.1f} s", flush=True)
    return 0

