"""PPO/SAC training pipeline (agents/train.py), trained-agent loading (agents/rl.py), the RL Zoo
route and the shipped pretrained agents."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.rl import SB3Agent, pretrained_agents
from agents.train import load_hyperparams, split_hyperparams, train
from qcar_env.config import EnvConfig

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"ppo": dict(timesteps=512, n_envs=4), "sac": dict(timesteps=400, n_envs=2)}


def _small_config(tmp_path: Path, algo: str) -> Path:
    """The shipped hyperparameters with tiny batches (same env_kwargs)."""
    import yaml

    hp = load_hyperparams(algo, "QuarterCarMR-v0")
    hp.update({"n_steps": 64, "batch_size": 64, "n_epochs": 2} if algo == "ppo" else
              {"learning_starts": 100, "batch_size": 32, "buffer_size": 2000})
    path = tmp_path / f"{algo}.yaml"
    path.write_text(yaml.safe_dump({"QuarterCarMR-v0": hp}))
    return path


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_short_run_saves_model_stats_metadata_and_loads_identically(tmp_path, algo):
    out = train(algo, config=_small_config(tmp_path, algo), seed=0, out=tmp_path / "run", progress_bar=False,
                eval_freq=200, checkpoint_freq=200, **SMALL[algo])
    for name in ("model.zip", "vecnormalize.pkl", "metadata.json"):
        assert (out / name).stat().st_size > 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["timesteps"] >= SMALL[algo]["timesteps"] and meta["algo"] == algo and meta["seed"] == 0
    assert meta["command"].startswith("qcar train")
    assert (out / "eval" / "evaluations.npz").exists()
    assert any((out / "tb").iterdir())
    # save -> load -> identical deterministic actions, through the policy interface
    cfg = EnvConfig.from_dict(meta["env_kwargs"])
    obs = np.random.default_rng(0).normal(size=(16, len(cfg.observation))).astype(np.float32)
    a1, a2 = SB3Agent(out), SB3Agent(out)
    a1.bind(cfg.observation, cfg)
    a2.bind(cfg.observation, cfg)
    v1, v2 = a1.act(obs), a2.act(obs)
    assert v1.tobytes() == v2.tobytes()
    assert np.all((v1 >= 0) & (v1 <= cfg.voltage_max))


def test_resume_continues_the_step_count(tmp_path):
    cfg = _small_config(tmp_path, "ppo")
    out = tmp_path / "run"
    train("ppo", config=cfg, timesteps=512, n_envs=4, out=out, progress_bar=False, eval_freq=10_000,
          checkpoint_freq=256)
    assert (out / "checkpoints" / "ppo_512_steps.zip").exists()
    train("ppo", config=cfg, timesteps=1024, n_envs=4, out=out, resume=True, progress_bar=False,
          eval_freq=10_000, checkpoint_freq=256)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["timesteps"] == 1024
    from stable_baselines3 import PPO

    assert PPO.load(str(out / "model.zip"), device="cpu").num_timesteps == 1024
    with pytest.raises(ValueError, match="no checkpoint"):
        train("ppo", config=cfg, timesteps=512, n_envs=4, out=tmp_path / "empty", resume=True, progress_bar=False)


ENTRIES = [(a, e) for a in ("ppo", "sac") for e in ("QuarterCarMR-v0", "QuarterCarMRSpencer-v0", "QuarterCarMRAuto-v0")]
ENTRIES += [("ppo", "QuarterCarMRAutoPreview-v0"), ("sac", "QuarterCarMRAutoPreview-v0")]


def test_hyperparameter_files_are_valid_for_every_env_id():
    import gymnasium as gym

    for algo, env_id in ENTRIES:
        hp, run = split_hyperparams(load_hyperparams(algo, env_id))
        cfg = EnvConfig.from_dict({**gym.spec(env_id).kwargs, **run["env_kwargs"]})
        assert cfg.normalized_action and run["n_timesteps"] > 0
    with pytest.raises(ValueError, match="ppo"):
        load_hyperparams("a2c", "QuarterCarMR-v0")


def test_rl_zoo_trains_with_the_shipped_config(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "QuarterCarMR-v0", "--gym-packages",
           "qcar_env", "--conf-file", str(ROOT / "configs/agents/ppo.yaml"), "-n", "256", "--log-folder",
           str(tmp_path), "--seed", "0", "--eval-freq", "-1", "--hyperparams", "n_envs:2", "n_steps:64",
           "batch_size:64", "n_epochs:1"]
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert list(tmp_path.rglob("QuarterCarMR-v0.zip"))


def test_pretrained_agents_load_and_act_in_the_benchmark(tmp_path):
    from agents.benchmark import load_suite, run_benchmark

    shipped = {(a.name, a.metadata["env_id"]) for algo in ("ppo", "sac") for a in pretrained_agents(algo)}
    assert {("ppo", "QuarterCarMR-v0"), ("sac", "QuarterCarMR-v0")} <= shipped
    for algo in ("ppo", "sac"):
        for a in pretrained_agents(algo):
            meta = a.metadata
            assert meta["command"].startswith("qcar train") and meta["timesteps"] > 0 and meta["wall_time_s"] > 0
    suite = load_suite({"name": "rl_smoke", "env": {"episode_seconds": 2.0},
                        "scenarios": {"iso_C": {"road": "iso_C"}}, "agents": ["passive", "fixed_0v", "ppo", "sac"],
                        "seeds": 2})
    result = run_benchmark(suite, tmp_path / "out", progress=False, figures=False)
    rows = [r for r in result.rows if r["agent"] in ("ppo", "sac")]
    assert len(rows) == 4
    assert all(np.isfinite(r["wk_rms_body_acceleration"]) for r in rows)
