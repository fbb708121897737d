"""The simulation API: rollouts of a policy or a constant voltage that are not a Gymnasium
episode, on the same kernel as the envs, returning named arrays.

    traj = qcar_env.simulate(5.0, damper="bouc_wen", road="paper_step", duration=10.0)
    traj.t, traj.z_s, traj.force            # sampled every sim_dt (record="substep")

``rollout`` runs a batch (one env per seed) and is what the benchmark and the reproduction use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np
from gymnasium.utils import seeding

from . import kernel as K
from .batch import Batch, draw_episode
from .config import EnvConfig

Policy = Any  # None | float | callable(obs (N, n_obs)) -> volts (N,) | object with .act(obs) [and .reset(n)]

__all__ = ["Trajectory", "simulate", "rollout", "as_policy"]


@dataclass
class Trajectory:
    """Named signal arrays of a rollout (SI units), shape (T,) or (N, T) for a batch.

    Signals (see :data:`qcar_env.kernel.SIGNALS`): t, z_s, dz_s, z_u, dz_u, ddz_s, ddz_u, travel,
    dtravel, voltage (applied), voltage_cmd, road, droad, force (MR), tyre_force (dynamic),
    contact_force, damper_state_0/1, e_road, e_visc, e_mr, e_stored. Also ``reward`` (per control
    step), ``obs`` (per control step, before each action), ``dt`` (sample period), ``road_spec``.
    """

    signals: dict[str, np.ndarray]
    reward: np.ndarray
    obs: np.ndarray
    dt: float
    control_dt: float
    road_spec: Any
    terminated: np.ndarray
    info: list[dict[str, Any]] = field(default_factory=list)

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(name)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "reward":
            return self.reward
        return self.signals[name]

    def __contains__(self, name: str) -> bool:
        return name == "reward" or name in self.signals

    def keys(self) -> Iterator[str]:
        yield from self.signals
        yield "reward"

    def select(self, i: int) -> "Trajectory":
        """Env i of a batch trajectory."""
        return Trajectory({k: v[i] for k, v in self.signals.items()}, self.reward[i], self.obs[i], self.dt,
                          self.control_dt, self.road_spec[i], self.terminated[i], self.info[i:i + 1])


def as_policy(policy: Policy) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[int], None]]:
    """(act, reset) callables for the accepted policy forms."""
    if policy is None:
        return (lambda obs: np.zeros(obs.shape[0])), (lambda n: None)
    if isinstance(policy, (int, float, np.floating, np.integer)):
        v = float(policy)
        if not np.isfinite(v):
            raise ValueError(f"constant voltage must be finite, got {policy!r}")
        return (lambda obs: np.full(obs.shape[0], v)), (lambda n: None)
    if hasattr(policy, "act"):
        reset = getattr(policy, "reset", None)
        return policy.act, (reset if callable(reset) else (lambda n: None))
    if callable(policy):
        return policy, (lambda n: None)
    raise ValueError(f"policy must be None, a voltage, a callable or an object with .act(obs); got {type(policy).__name__}")


def rollout(cfg: EnvConfig, policy: Policy = None, seeds: Sequence[int] = (0,), roads: Sequence[Any] | None = None,
            duration: float | None = None, record: str = "substep") -> Trajectory:
    """Run one episode per seed, batched through the kernel, and return the (N, T) trajectory.

    Env i draws its episode (road, randomisation) exactly as ``QuarterCarMR-v0`` reset with
    ``seed=seeds[i]`` would; ``roads[i]`` overrides its road like ``options={"road": ...}``.
    ``duration`` defaults to ``cfg.episode_seconds``. ``record``: "substep" samples every
    sim_dt, "control" every control_dt. The policy sees the env's observation.
    """
    if record not in ("substep", "control"):
        raise ValueError(f"unknown record mode {record!r}; valid: ['substep', 'control']")
    seeds = list(seeds)
    n = len(seeds)
    if n == 0:
        raise ValueError("rollout needs at least one seed")
    if roads is not None and len(roads) != n:
        raise ValueError(f"roads has {len(roads)} entries for {n} seeds")
    duration = cfg.episode_seconds if duration is None else float(duration)
    steps = int(round(duration / cfg.control_dt))
    if steps < 1:
        raise ValueError(f"duration {duration!r} is shorter than one control step")
    act, reset = as_policy(policy)
    batch = Batch(cfg, n, K.AUTORESET_NONE, max_steps=0, record=(record == "substep"), energies=True)
    specs, infos = [], []
    for i, s in enumerate(seeds):
        rng, _ = seeding.np_random(int(s))
        row, info = draw_episode(cfg, rng, None if roads is None else roads[i])
        batch.set_spec(i, row)
        specs.append(info["road_spec"])
        infos.append(info)
    batch.reset()
    reset(n)
    n_sub = cfg.n_substeps
    per = n_sub if record == "substep" else 1
    sig = np.empty((n, steps * per + 1, K.N_SIG))
    sig[:, 0] = batch.sig.T
    obs = np.empty((n, steps, batch.obs.shape[1]), dtype=np.float32)
    reward = np.empty((n, steps))
    terminated = np.zeros(n, dtype=bool)
    for k in range(steps):
        o = batch.obs.copy()
        obs[:, k] = o
        a = np.asarray(act(o), dtype=np.float64).reshape(n)
        batch.step(a)  # (ValueError naming the envs for non-finite actions)
        reward[:, k] = batch.out[K.OUT_REWARD]
        terminated |= batch.flags[K.FLAG_TERMINATED]
        if per == 1:
            sig[:, k + 1] = batch.sig.T
        else:
            sig[:, 1 + k * n_sub:1 + (k + 1) * n_sub] = batch.rec
    signals = {name: sig[:, :, j] for j, name in enumerate(K.SIGNALS)}
    dt = cfg.sim_dt if per > 1 else cfg.control_dt
    return Trajectory(signals, reward, obs, dt, cfg.control_dt, specs, terminated, infos)


def simulate(policy: Policy = None, *, duration: float | None = None, seed: int = 0, record: str = "substep",
             config: EnvConfig | Mapping[str, Any] | None = None, **env_kwargs: Any) -> Trajectory:
    """Simulate one episode of a policy or constant voltage [V]; env arguments as for
    ``QuarterCarMR-v0`` (``vehicle``, ``damper``, ``road``, ``damper_input``, ``voltage_lag``,
    ``sim_dt``, ...). Returns a Trajectory with arrays of shape (T,)."""
    if isinstance(config, EnvConfig):
        if env_kwargs:
            raise ValueError("pass either an EnvConfig or env keyword arguments, not both")
        cfg = config
    else:
        cfg = EnvConfig.from_dict(config or {}, **env_kwargs)
    return rollout(cfg, policy, [seed], None, duration, record).select(0)
