"""Trained runs as benchmark rows (``run:PATH``), the preview agents, ``qcar train``'s report and
``qcar search``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.rl import SB3Agent
from agents.train import load_hyperparams, train

SHORT = {"n_steps": 32, "batch_size": 64, "n_epochs": 1}


def _config(tmp_path: Path, env_id: str) -> Path:
    hp = {**load_hyperparams("ppo", env_id), **SHORT}
    hp["env_kwargs"] = {**hp.get("env_kwargs", {}), "episode_seconds": 0.5}
    path = tmp_path / f"ppo_{env_id}.yaml"
    path.write_text(yaml.safe_dump({env_id: hp}))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("runs")
    out = {}
    for env_id in ("QuarterCarMRAuto-v0", "QuarterCarMRAutoPreview-v0", "QuarterCarMR-v0"):
        out[env_id] = train("ppo", env_id, timesteps=256, n_envs=4, out=tmp / env_id, config=_config(tmp, env_id),
                            progress_bar=False, eval_freq=128, checkpoint_freq=10_000)
    return out


def _suite(agents: list[str], preview: bool = False) -> dict:
    env = {"config": "auto_preview" if preview else "auto", "episode_seconds": 1.0}
    return {"name": "runs_smoke", "env": env, "scenarios": {"iso_C": {"kind": "iso8608", "class": "C", "speed": 20.0}},
            "agents": agents, "seeds": 2, "validation_seeds": {"first": 1000, "count": 2}}


def test_run_rows_in_a_short_benchmark(runs, tmp_path):
    from agents.benchmark import load_suite, run_benchmark

    auto, preview = runs["QuarterCarMRAuto-v0"], runs["QuarterCarMRAutoPreview-v0"]
    suite = load_suite(_suite(["passive", f"run:{auto}", f"run:{preview}"]))
    result = run_benchmark(suite, tmp_path / "out", progress=False, figures=False)
    labels = {r["agent"] for r in result.rows}
    assert {f"run:{auto.name}", f"run:{preview.name}"} <= labels
    assert all(np.isfinite(r["wk_rms_body_acceleration"]) for r in result.rows)
    # the run rows act as the run's own policy: the same a_w as a rollout of SB3Agent by hand
    from qcar_env.simulation import rollout

    from agents.benchmark.cell_env import cell_config
    row = next(r for r in suite.rows if r.label == f"run:{preview.name}")
    agent = row.make()
    cfg = cell_config(suite, row, suite.scenarios[0], agent)
    assert cfg.preview == agent.preview and len(agent.preview) == 10
    agent.bind(cfg.obs_names, cfg)
    tr = rollout(cfg, agent, suite.seeds, roads=[suite.scenarios[0].road] * 2)
    ours = [r["wk_rms_body_acceleration"] for r in result.rows if r["agent"] == row.label]
    from qcar_env.metrics import summarize

    by_hand = [summarize(tr.select(i), tr.dt, cfg.vehicle.static_load)["wk_rms_body_acceleration"] for i in range(2)]
    np.testing.assert_allclose(ours, by_hand, rtol=1e-12)


def test_a_run_trained_for_another_env_raises_naming_it(runs):
    from agents.benchmark import load_suite

    paper = runs["QuarterCarMR-v0"]
    with pytest.raises(ValueError, match="QuarterCarMR-v0"):
        load_suite(_suite(["passive", f"run:{paper}"]))
    with pytest.raises(ValueError, match="metadata.json"):
        load_suite(_suite(["passive", f"run:{paper.parent / 'nowhere'}"]))


def test_save_load_gives_identical_actions_with_preview(runs):
    import gymnasium as gym

    path = runs["QuarterCarMRAutoPreview-v0"]
    env = gym.make("QuarterCarMRAutoPreview-v0", **json.loads((path / "metadata.json").read_text())["env_kwargs"])
    obs, _ = env.reset(seed=4)
    a1, a2 = SB3Agent(path), SB3Agent(path)
    for a in (a1, a2):
        a.bind(env.unwrapped.obs_names, env.unwrapped.config)
        a.reset(1)
    for _ in range(30):
        v1, v2 = a1.act(obs[None]), a2.act(obs[None])
        assert v1.tobytes() == v2.tobytes() and 0.0 <= v1[0] <= 5.0
        obs, *_ = env.step(v1.astype(np.float32))


def test_train_command_reports_the_final_evaluation_and_paths(tmp_path, capsys):
    from agents.cli import main

    rc = main(["train", "--algo", "ppo", "--env", "QuarterCarMRAuto-v0", "--timesteps", "128", "--n-envs", "4",
               "--config", str(_config(tmp_path, "QuarterCarMRAuto-v0")), "--out", str(tmp_path / "r"),
               "--eval-freq", "128", "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "final evaluation: return" in out and "validation roads" in out
    assert str(tmp_path / "r" / "model.zip") in out and "TensorBoard logs:" in out
    meta = json.loads((tmp_path / "r" / "metadata.json").read_text())
    assert np.isfinite(meta["final_eval"]["mean_return"]) and any((tmp_path / "r" / "tb").iterdir())


def test_search_runs_trials_and_writes_the_best_config(tmp_path):
    from agents.search import search

    cfg = _config(tmp_path, "QuarterCarMRAuto-v0")
    entry = yaml.safe_load(cfg.read_text())
    entry["QuarterCarMRAuto-v0"]["n_envs"] = 2  # a trial's sampled n_steps x 2 envs per rollout
    cfg.write_text(yaml.safe_dump(entry))
    s = search("ppo", "QuarterCarMRAuto-v0", trials=2, timesteps=64, out=tmp_path / "study", config=cfg,
               eval_freq=32, n_startup=1)
    assert len(s["trials"]) == 2 and s["best_trial"] in (0, 1)
    best = yaml.safe_load((tmp_path / "study" / "best.yaml").read_text())["QuarterCarMRAuto-v0"]
    assert best["gamma"] == s["params"]["gamma"] and best["env_kwargs"]["episode_seconds"] == 0.5
    # the written entry is a valid one: its algorithm kwargs build the model
    from stable_baselines3 import PPO

    from agents.train import make_vec_env, split_hyperparams
    hp, run = split_hyperparams(load_hyperparams("ppo", "QuarterCarMRAuto-v0", tmp_path / "study" / "best.yaml"))
    assert run["residual"]["base"] == "clipped_optimal"
    PPO(env=make_vec_env("QuarterCarMRAuto-v0", 2, run["env_kwargs"]), device="cpu", **hp)


def test_pretrained_rows_pick_the_agent_of_the_env(tmp_path):
    from agents.rl import PretrainedAgent, pretrained_agents
    from qcar_env.config import EnvConfig

    ids = {a.metadata["env_id"] for a in pretrained_agents("ppo")}
    if not {"QuarterCarMRAuto-v0", "QuarterCarMRAutoPreview-v0"} <= ids:
        pytest.fail(f"shipped PPO agents for the auto ids missing: {sorted(ids)}")
    row = PretrainedAgent("ppo")
    assert row._pick(EnvConfig.from_dict(config="auto")).metadata["env_id"] == "QuarterCarMRAuto-v0"
    assert row._pick(EnvConfig.from_dict(config="auto_preview")).metadata["env_id"] == "QuarterCarMRAutoPreview-v0"
    assert row._pick(EnvConfig.from_dict({})).metadata["env_id"] == "QuarterCarMR-v0"
    with pytest.raises(ValueError, match="no pretrained 'ppo' agent for env"):
        PretrainedAgent("ppo", env="CartPole-v1")
    pinned = PretrainedAgent("ppo", env="QuarterCarMRAutoPreview-v0")  # as the suite's ppo_preview row
    assert len(pinned.preview) == 10 and "road" in pinned.signals_for(EnvConfig.from_dict(config="auto"))
    with pytest.raises(ValueError, match="does not serve"):
        pinned.signals_for(EnvConfig.from_dict({}))


def test_a_suite_hash_does_not_depend_on_where_the_checkout_lives(tmp_path):
    """The shipped agents are named relative to the package in the resolved config; a copy of a run
    elsewhere is named as given, and both carry the model's digest."""
    import shutil

    from agents.rl import PRETRAINED_DIR, PretrainedAgent, SB3Agent

    for model in PretrainedAgent("ppo").describe()["models"]:
        assert model["model"].startswith("pretrained/ppo/") and str(PRETRAINED_DIR) not in model["model"]
    src = PRETRAINED_DIR / "ppo" / "QuarterCarMR-v0"
    shutil.copytree(src, tmp_path / "run")
    here, there = SB3Agent(src).describe(), SB3Agent(tmp_path / "run").describe()
    assert here["model"] == "pretrained/ppo/QuarterCarMR-v0" and there["model"] == str(tmp_path / "run")
    assert here["sha256"] == there["sha256"]


@pytest.mark.parametrize("algo, hp", [
    ("tqc", {"policy": "MlpPolicy", "learning_starts": 32, "batch_size": 32, "buffer_size": 1000,
             "policy_kwargs": "dict(net_arch=[32, 32])"}),
    ("recurrent_ppo", {"policy": "MlpLstmPolicy", "n_steps": 32, "batch_size": 64, "n_epochs": 1,
                       "policy_kwargs": "dict(lstm_hidden_size=16, net_arch=[16])"}),
])
def test_sb3_contrib_algorithms_train_and_act_through_the_agent(tmp_path, algo, hp):
    import gymnasium as gym

    entry = {"n_envs": 2, "normalize": "dict(norm_obs=True, norm_reward=False)", **hp,
             "env_kwargs": {"config": "auto", "normalized_action": True, "episode_seconds": 0.3}}
    (tmp_path / "hp.yaml").write_text(yaml.safe_dump({"QuarterCarMR-v0": entry}))
    out = train(algo, "QuarterCarMR-v0", timesteps=96, out=tmp_path / "run", config=tmp_path / "hp.yaml",
                progress_bar=False, eval_freq=10_000, checkpoint_freq=10_000)
    agent = SB3Agent(out)
    env = gym.make("QuarterCarMR-v0", **{**entry["env_kwargs"], "normalized_action": False})
    agent.bind(env.unwrapped.obs_names, env.unwrapped.config)
    agent.reset(1)
    obs, _ = env.reset(seed=0)
    v = [agent.act(obs[None]) for _ in range(3)]
    assert all(0.0 <= x[0] <= 5.0 for x in v)
    if algo == "recurrent_ppo":
        assert agent._state is not None and not agent._starts.any()  # the hidden state is carried
