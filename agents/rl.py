"""Trained stable-baselines3 agents behind the controllers' policy interface.

A run folder (``qcar train`` output, or ``agents/pretrained/<algo>/<env id>/``) holds
``model.zip``, ``vecnormalize.pkl`` (observation statistics) and ``metadata.json``. ``SB3Agent``
reads the observation signals the model was trained on, normalises them with the saved
statistics, takes the deterministic action and maps it to volts.

Loading a run folder unpickles its ``vecnormalize.pkl`` and SB3's ``model.zip`` (which holds
pickled objects too), as SB3 itself does: load only folders you trust (a ``run:PATH`` benchmark
row loads one).

Importing this module registers the benchmark rows ``ppo`` and ``sac``: the shipped pretrained
agent of that algorithm whose training env matches the scenario's env (vehicle, damper, wiring,
lag, v_max), chosen when the agent is bound to the scenario's env.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from qcar_env.config import OBSERVABLE

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: algorithm name -> (module, class) of stable-baselines3 and sb3-contrib
ALGO_CLASSES: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"), "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"), "crossq": ("sb3_contrib", "CrossQ"),
    "recurrent_ppo": ("sb3_contrib", "RecurrentPPO"),
}
#: algorithms whose policies keep a hidden state between steps
RECURRENT = ("recurrent_ppo",)


def algo_class(algo: str):
    """The SB3 / sb3-contrib class of ``algo`` (ValueError naming the valid ones)."""
    import importlib

    if algo not in ALGO_CLASSES:
        raise ValueError(f"unknown algo {algo!r}; valid: {list(ALGO_CLASSES)}")
    module, name = ALGO_CLASSES[algo]
    return getattr(importlib.import_module(module), name)


#: env properties a policy depends on; a pretrained model serves an env that matches them all
MATCH_KEYS = ("vehicle", "damper", "damper_input", "voltage_lag", "v_max", "control_dt", "sim_dt")


def training_config(metadata: dict[str, Any]):
    """The EnvConfig an agent was trained on (its env id's registered arguments + env_kwargs)."""
    import gymnasium as gym

    import qcar_env  # noqa: F401  (registers the ids)
    from qcar_env.config import EnvConfig

    spec = gym.spec(metadata["env_id"])
    return EnvConfig.from_dict({**(spec.kwargs or {}), **metadata.get("env_kwargs", {})})


def _model_name(path: Path) -> str:
    """A run folder's name for a config hash: a shipped agent's relative to the package (so the hash
    is the same in every checkout), any other run's as given."""
    try:
        return "pretrained/" + path.resolve().relative_to(PRETRAINED_DIR).as_posix()
    except ValueError:
        return str(path)


def _signature(cfg) -> tuple:
    return (cfg.vehicle, cfg.damper, cfg.damper_input, cfg.voltage_lag, cfg.voltage_max, cfg.control_dt, cfg.sim_dt)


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
        if self.name not in ALGO_CLASSES:
            raise ValueError(f"{path}: unknown algo {self.name!r}; valid: {list(ALGO_CLASSES)}")
        #: the observation's columns the model reads, in its order (signals, then road preview points)
        self.columns: tuple[str, ...] = tuple(self.metadata["observation"])
        #: the sensed signals among them
        self.signals: tuple[str, ...] = tuple(c for c in self.columns if c in OBSERVABLE)
        #: the road preview it was trained with (look-ahead times [s]; () for none): a benchmark
        #: cell of this agent observes it
        self.preview: tuple[float, ...] = training_config(self.metadata).preview
        #: a residual policy's base law (``agents.residual``), None for a plain one
        self.residual = None
        if self.metadata.get("residual"):
            from .residual import Residual

            self.residual = Residual(self.metadata["residual"])
            self.signals = tuple(dict.fromkeys((*self.signals, *self.residual.signals)))
        self.normalized_action = bool(self.metadata.get("normalized_action", False))
        self._model = None
        self._state = None  # a recurrent policy's hidden state, and its episode starts
        self._starts: np.ndarray | None = None
        self._obs_rms = None
        self._idx: np.ndarray | None = None
        self._v_max = float(self.metadata.get("v_max", 5.0))

    def _load(self) -> None:
        self._model = algo_class(self.name).load(str(self.path / "model.zip"), device="cpu")
        vn = self.path / "vecnormalize.pkl"
        if vn.exists():
            with open(vn, "rb") as fh:
                self._vecnorm = pickle.load(fh)
        else:
            self._vecnorm = None

    def serves(self, cfg) -> bool:
        """Whether ``cfg`` is the plant this agent was trained on."""
        return _signature(training_config(self.metadata)) == _signature(cfg)

    def describe(self) -> dict[str, Any]:
        digest = hashlib.sha256((self.path / "model.zip").read_bytes()).hexdigest()[:16]
        return {"algo": self.name, "model": _model_name(self.path), "sha256": digest,
                "env_id": self.metadata["env_id"], "timesteps": self.metadata.get("timesteps")}

    def bind(self, obs_names: Sequence[str], cfg) -> None:
        if not self.serves(cfg):
            raise ValueError(f"agent {self.name!r} ({self.path}) was trained on {self.metadata['env_id']} "
                             f"with {self.metadata.get('env_kwargs')}; it does not serve this env "
                             f"(vehicle/damper/wiring/lag/v_max/steps differ)")
        missing = [s for s in self.columns if s not in obs_names]
        if missing:
            raise ValueError(f"agent {self.name!r} ({self.path}) needs observation columns {missing}; the env "
                             f"observes {list(obs_names)}")
        self._idx = np.array([list(obs_names).index(s) for s in self.columns])
        self._v_max = float(cfg.voltage_max)
        if self.residual is not None:
            self.residual.bind(obs_names, cfg)
        if self._model is None:
            self._load()

    def reset(self, num_envs: int) -> None:
        self._state = None  # a recurrent policy's hidden state
        self._starts = np.ones(int(num_envs), dtype=bool)
        if self.residual is not None:
            self.residual.reset(num_envs)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._model is None or self._idx is None:
            raise RuntimeError("call bind(obs_names, cfg) before act()")
        x = np.asarray(obs, dtype=np.float32)[:, self._idx]
        if self._vecnorm is not None:
            x = self._vecnorm.normalize_obs(x)
        if self.name in RECURRENT:
            starts = self._starts
            if starts is None or starts.shape[0] != len(x):
                starts = np.ones(len(x), dtype=bool)
            a, self._state = self._model.predict(x, state=self._state, episode_start=starts, deterministic=True)
            self._starts = np.zeros(len(x), dtype=bool)
        else:
            a, _ = self._model.predict(x, deterministic=True)
        a = np.asarray(a, dtype=np.float64).reshape(len(x))
        if self.residual is not None:
            return self.residual.volts(obs, a)
        if self.normalized_action:
            a = 0.5 * (np.clip(a, -1.0, 1.0) + 1.0) * self._v_max
        return np.clip(a, 0.0, self._v_max)


def pretrained_agents(algo: str) -> list[SB3Agent]:
    """The shipped pretrained agents of ``algo`` ("ppo" or "sac"), one per training env."""
    root = PRETRAINED_DIR / algo
    return [SB3Agent(p.parent) for p in sorted(root.glob("*/model.zip"))]


def load_pretrained(algo: str, env_id: str = "QuarterCarMR-v0") -> SB3Agent:
    """The shipped pretrained agent of ``algo`` for ``env_id``."""
    p = PRETRAINED_DIR / algo / env_id
    if not (p / "model.zip").exists():
        raise ValueError(f"no pretrained {algo!r} agent in {p}; train one with `qcar train --algo {algo} --env {env_id}`")
    return SB3Agent(p)


class PretrainedAgent:
    """Benchmark row ``ppo``/``sac``: delegates to the pretrained agent whose training env
    matches the env it is bound to."""

    def __init__(self, algo: str, env: str | None = None) -> None:
        self.name = algo
        self._agents = pretrained_agents(algo)
        if not self._agents:
            raise ValueError(f"no pretrained {algo!r} agent under {PRETRAINED_DIR / algo}")
        if env is not None:
            ids = [a.metadata["env_id"] for a in self._agents]
            if env not in ids:
                raise ValueError(f"no pretrained {algo!r} agent for env {env!r}; pretrained for: {ids}")
            self._agents = [a for a in self._agents if a.metadata["env_id"] == env]
        self._active: SB3Agent | None = None
        self.signals = tuple(dict.fromkeys(s for a in self._agents for s in a.signals))
        #: with ``env`` given, the road preview of that env's agent (the benchmark's cell observes
        #: it); otherwise None: the agent follows the cell's env
        self.preview = self._agents[0].preview if env is not None else None

    def signals_for(self, cfg) -> tuple[str, ...]:
        return self._pick(cfg).signals

    def _pick(self, cfg) -> SB3Agent:
        """The agent trained on ``cfg``'s plant with ``cfg``'s road preview (without one: an
        agent of that plant trained without preview); with ``env`` given, that env's agent."""
        if self.preview is not None:
            if self._agents[0].serves(cfg):
                return self._agents[0]
            raise ValueError(f"the pretrained {self.name!r} agent of {self._agents[0].metadata['env_id']} does not "
                             f"serve this env (damper {cfg.damper.name!r}, vehicle m_s={cfg.vehicle.m_s})")
        for a in self._agents:
            if a.serves(cfg) and a.preview == tuple(cfg.preview):
                return a
        for a in self._agents:
            if a.serves(cfg) and not a.preview:
                return a
        envs = [a.metadata["env_id"] for a in self._agents]
        raise ValueError(f"no pretrained {self.name!r} agent serves this env (damper {cfg.damper.name!r}, "
                         f"vehicle m_s={cfg.vehicle.m_s}, preview {list(cfg.preview)}); pretrained for: {envs}")

    def describe(self) -> dict[str, Any]:
        return {"algo": self.name, "models": [a.describe() for a in self._agents]}

    def bind(self, obs_names: Sequence[str], cfg) -> None:
        self._active = self._pick(cfg)
        self._active.bind(obs_names, cfg)

    def reset(self, num_envs: int) -> None:
        if self._active is not None:
            self._active.reset(num_envs)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._active is None:
            raise RuntimeError("call bind(obs_names, cfg) before act()")
        return self._active.act(obs)


def _factory(algo: str):
    def make(env: str | None = None, **overrides: Any) -> PretrainedAgent:
        if overrides:
            raise ValueError(f"{algo}: a pretrained agent takes only 'env' (an env id); unexpected "
                             f"{sorted(overrides)}")
        return PretrainedAgent(algo, env)

    return make


def _register() -> None:
    from .controllers import is_registered, register_agent

    for algo in ("ppo", "sac"):
        if not is_registered(algo):
            register_agent(algo, _factory(algo),
                           description=f"pretrained {algo.upper()} (stable-baselines3), deterministic actions")


_register()
