"""Trained stable-baselines3 agents behind the controllers' policy interface.

A run folder (``qcar train`` output, or ``agents/pretrained/<algo>/``) holds ``model.zip``,
``vecnormalize.pkl`` (observation statistics) and ``metadata.json``. ``SB3Agent`` reads the
observation signals the model was trained on, normalises them with the saved statistics, takes
the deterministic action and maps it to volts.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Sequence

import numpy as np

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


class SB3Agent:
    """A saved PPO/SAC model as a controller: ``bind``, ``reset``, ``act(obs) -> volts``."""

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        meta_path = path / "metadata.json"
        if not meta_path.exists():
            raise ValueError(f"{path} is not a trained-agent folder (no metadata.json)")
        self.path = path
        self.metadata = json.loads(meta_path.read_text())
        self.name = self.metadata["algo"]
        self.signals: tuple[str, ...] = tuple(self.metadata["observation"])
        self.normalized_action = bool(self.metadata.get("normalized_action", False))
        self._model = None
        self._obs_rms = None
        self._idx: np.ndarray | None = None
        self._v_max = float(self.metadata.get("v_max", 5.0))

    def _load(self) -> None:
        from stable_baselines3 import PPO, SAC

        cls = {"ppo": PPO, "sac": SAC}[self.name]
        self._model = cls.load(str(self.path / "model.zip"), device="cpu")
        vn = self.path / "vecnormalize.pkl"
        if vn.exists():
            with open(vn, "rb") as fh:
                self._vecnorm = pickle.load(fh)
        else:
            self._vecnorm = None

    def bind(self, obs_names: Sequence[str], cfg) -> None:
        missing = [s for s in self.signals if s not in obs_names]
        if missing:
            raise ValueError(f"agent {self.name!r} needs observation signals {missing}; the env observes {list(obs_names)}")
        self._idx = np.array([list(obs_names).index(s) for s in self.signals])
        self._v_max = float(cfg.voltage_max)
        if self._model is None:
            self._load()

    def reset(self, num_envs: int) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._model is None or self._idx is None:
            raise RuntimeError("call bind(obs_names, cfg) before act()")
        x = np.asarray(obs, dtype=np.float32)[:, self._idx]
        if self._vecnorm is not None:
            x = self._vecnorm.normalize_obs(x)
        a, _ = self._model.predict(x, deterministic=True)
        a = np.asarray(a, dtype=np.float64).reshape(len(x))
        if self.normalized_action:
            a = 0.5 * (np.clip(a, -1.0, 1.0) + 1.0) * self._v_max
        return np.clip(a, 0.0, self._v_max)


def pretrained_path(algo: str) -> Path:
    return PRETRAINED_DIR / algo


def load_pretrained(algo: str) -> SB3Agent:
    """The shipped pretrained agent for ``algo`` ("ppo" or "sac")."""
    p = pretrained_path(algo)
    if not (p / "model.zip").exists():
        raise ValueError(f"no pretrained {algo!r} agent in {p}; train one with `qcar train --algo {algo}`")
    return SB3Agent(p)
