"""PPO/SAC training pipeline (agents/train.py), trained-agent loading (agents/rl.py), the RL Zoo
route and the shipped pretrained agents."""

from __future__ import annotations

import json
import os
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
ENTRIES += [(a, e) for a in ("ppo", "sac") for e in ("QuarterCarMRRL-v0", "QuarterCarMRSpencerRL-v0")]


def test_hyperparameter_files_are_valid_for_every_env_id():
    import gymnasium as gym

    for algo, env_id in ENTRIES:
        hp, run = split_hyperparams(load_hyperparams(algo, env_id))
        cfg = EnvConfig.from_dict({**gym.spec(env_id).kwargs, **run["env_kwargs"]})
        assert cfg.normalized_action and run["n_timesteps"] > 0
    with pytest.raises(ValueError, match="ppo"):
        load_hyperparams("a2c", "QuarterCarMR-v0")


#: the entries that the RL Zoo runs (no env_kwargs, which rl-zoo3 2.9.2 leaves out of its eval env)
#: -> the entry that `qcar train` and the shipped agents use, on the same env
ZOO_IDS = {"QuarterCarMRRL-v0": "QuarterCarMR-v0", "QuarterCarMRSpencerRL-v0": "QuarterCarMRSpencer-v0"}


def _zoo(tmp_path: Path, algo: str, env_id: str, *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "qcar_env",
           "--conf-file", str(ROOT / f"configs/agents/{algo}.yaml"), "-f", str(tmp_path / "logs"), *args]
    # this checkout's qcar_env, not an installed copy
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res


def test_zoo_entries_need_no_env_kwargs_and_train_the_shipped_agents_env():
    import gymnasium as gym

    for algo in ("ppo", "sac"):
        for zoo_id, qcar_id in ZOO_IDS.items():
            hp = load_hyperparams(algo, zoo_id)
            assert "env_kwargs" not in hp
            qcar_hp = load_hyperparams(algo, qcar_id)
            assert {k: v for k, v in qcar_hp.items() if k != "env_kwargs"} == hp
            meta = json.loads((ROOT / "agents/pretrained" / algo / qcar_id / "metadata.json").read_text())
            shipped = EnvConfig.from_dict({**gym.spec(meta["env_id"]).kwargs, **meta["env_kwargs"]})
            assert EnvConfig.from_dict(gym.spec(zoo_id).kwargs) == shipped
            assert EnvConfig.from_dict({**gym.spec(qcar_id).kwargs, **qcar_hp["env_kwargs"]}) == shipped
        # the residual entries are qcar-train only: the zoo passes unknown keys to the algorithm
        assert "residual" in load_hyperparams(algo, "QuarterCarMRAuto-v0")


@pytest.mark.parametrize("env_id,extra", [("QuarterCarMRRL-v0", ()),
                                          ("QuarterCarMR-v0", ("--env-kwargs", "config:'rl'"))])
def test_rl_zoo_trains_and_evaluates_with_the_shipped_config(tmp_path, env_id, extra):
    import gymnasium as gym

    _zoo(tmp_path, "ppo", env_id, *extra, "-n", "256", "--seed", "0", "--eval-freq", "128", "--eval-episodes",
         "2", "--hyperparams", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1")
    run = tmp_path / "logs" / "ppo" / f"{env_id}_1"
    assert (run / f"{env_id}.zip").stat().st_size > 0
    ev = np.load(run / "evaluations.npz")
    cfg = EnvConfig.from_dict(gym.spec("QuarterCarMRRL-v0").kwargs)
    assert list(ev["timesteps"]) == [128, 256]
    assert ev["results"].shape == ev["ep_lengths"].shape == (2, 2)
    assert np.all(ev["ep_lengths"] == cfg.max_episode_steps) and np.all(np.isfinite(ev["results"]))
    import pickle

    with open(run / env_id / "vecnormalize.pkl", "rb") as fh:
        assert pickle.load(fh).obs_rms.mean.shape == (len(cfg.observation),)


def test_rl_zoo_optimize_completes_its_trials(tmp_path):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    # seed 2: the random sampler's first two PPO trials have n_steps 32 (quick)
    _zoo(tmp_path, "ppo", "QuarterCarMRRL-v0", "-n", "256", "--seed", "2", "-optimize", "--n-trials", "2",
         "--n-jobs", "1", "--sampler", "random", "--pruner", "median", "--eval-episodes", "1", "--no-optim-plots",
         "--hyperparams", "n_envs:2", "--storage", str(tmp_path / "study.log"), "--study-name", "qcar")
    storage = JournalStorage(JournalFileBackend(str(tmp_path / "study.log")))
    study = optuna.load_study(study_name="qcar", storage=storage)
    done = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(done) == 2 and all(np.isfinite(t.value) for t in done)
    assert {"learning_rate", "n_steps_pow", "batch_size_pow"} <= set(study.best_params)
    assert list((tmp_path / "logs" / "ppo").glob("report_QuarterCarMRRL-v0_2-trials-256-random-median_*.csv"))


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
