"""Residual policies: an RL action added to a classical law's voltage.

Residual reinforcement learning (Johannink et al., ICRA 2019; Silver et al., arXiv:1812.06298)
starts from a working controller and learns only the correction: the applied voltage is

    v = clip(v_base(obs) + scale * v_max * a, 0, v_max),   a in [-1, 1] the policy's action,

with ``v_base`` a registered controller (``clipped_optimal`` with the ``auto`` gains, say). At
a = 0 the policy is the base law, so training starts at its performance. ``ResidualVecEnv``
wraps the SB3 vector env for training; ``Residual`` applies the same map when a trained run
acts (``rl.SB3Agent``). The base law reads the raw observation (below VecNormalize); a law with
internal state keeps it across an env's autoreset (the laws used here are memoryless).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping, Sequence

import numpy as np

from . import controllers as ctl

__all__ = ["Residual", "ResidualVecEnv", "RESIDUAL_KEYS"]

#: the keys of a hyperparameter entry's ``residual:`` mapping
RESIDUAL_KEYS = ("base", "setting", "scale")


class Residual:
    """The map (base law, scale) from a policy's action in [-1, 1] to volts."""

    def __init__(self, spec: Mapping[str, Any]) -> None:
        unknown = set(spec) - set(RESIDUAL_KEYS)
        if unknown or "base" not in spec:
            raise ValueError(f"residual: need 'base' (a controller name), optional 'setting' and 'scale'; "
                             f"got keys {sorted(spec)}; valid keys: {list(RESIDUAL_KEYS)}")
        self.spec = {"base": str(spec["base"]), "setting": spec.get("setting"), "scale": float(spec.get("scale", 0.5))}
        if not 0 < self.spec["scale"] <= 1:
            raise ValueError(f"residual.scale must be in (0, 1], got {self.spec['scale']!r}")
        self.base = ctl.make_agent(self.spec["base"], setting=self.spec["setting"])
        self.signals: tuple[str, ...] = tuple(getattr(self.base, "signals", ()))
        self.v_max = 5.0

    def signals_for(self, cfg: Any) -> tuple[str, ...]:
        f = getattr(self.base, "signals_for", None)
        return tuple(f(cfg)) if callable(f) else self.signals

    def bind(self, obs_names: Sequence[str], cfg: Any) -> None:
        self.base.bind(list(obs_names), replace(cfg, normalized_action=False))  # the base law in volts
        self.v_max = float(cfg.voltage_max)

    def reset(self, num_envs: int) -> None:
        self.base.reset(int(num_envs))

    def volts(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The applied voltages (N,) for raw observations ``obs`` and actions in [-1, 1]."""
        v = np.asarray(self.base.act(obs), dtype=np.float64).reshape(-1)
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        return np.clip(v + self.spec["scale"] * self.v_max * a, 0.0, self.v_max)


def ResidualVecEnv(venv: Any, spec: Mapping[str, Any]) -> Any:
    """An SB3 ``VecEnvWrapper`` whose action in [-1, 1] is the residual on ``spec``'s base law
    (``Residual``) over ``venv`` (an SB3 VecEnv over the native vector env, normalised action)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _Residual(VecEnvWrapper):
        def __init__(self) -> None:
            super().__init__(venv)
            self.residual = Residual(spec)
            cfg = venv.get_attr("config")[0]
            if not cfg.normalized_action:
                raise ValueError("a residual policy trains on an env with normalized_action: true")
            self.residual.bind(venv.get_attr("obs_names")[0], cfg)
            self._obs: np.ndarray | None = None

        def reset(self) -> np.ndarray:
            self._obs = self.venv.reset()
            self.residual.reset(self.num_envs)
            return self._obs

        def step_async(self, actions: np.ndarray) -> None:
            v = self.residual.volts(self._obs, actions)
            self.venv.step_async((2.0 * v / self.residual.v_max - 1.0).reshape(-1, 1))

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self._obs = obs
            return obs, rewards, dones, infos

    return _Residual()
