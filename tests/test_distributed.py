"""Benchmark cells as Ray tasks (agents.benchmark.parallel): the same results at 1 and 2 workers,
resume after an interrupted parallel run, a failing cell reported by name, the CLI's embedded Ray.
Tiny suites (1 s episodes, 2 seeds); one embedded Ray (2 CPUs) for the module."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from agents import benchmark as bm
from agents import distributed
from agents.cli import main as cli_main

ray = pytest.importorskip("ray")

HERE = Path(__file__).resolve().parent
ORACLE = {"agent": "oracle", "params": {"starts": ["mid"], "maxiter": 5, "time_limit": None}}
TINY = {
    "name": "tiny_ray",
    "env": {"episode_seconds": 1.0},
    "seeds": 2,
    "scenarios": {
        "step": {"road": {"kind": "step", "t0": 0.2, "height": 0.02}},
        "noise": {"road": "paper_noise", "skip": 0.1},
    },
    "agents": ["passive", "skyhook_onoff", "clipped_optimal", ORACLE],
}


@pytest.fixture(scope="module")
def ray_local():
    """One embedded Ray for the module; its workers inherit PYTHONPATH, which then holds tests/
    (for the plugin ray_test_agents)."""
    if ray.is_initialized():
        ray.shutdown()
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(HERE)] + ([old] if old else []))
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        yield ray
    finally:
        ray.shutdown()
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old


def run(out, suite=TINY, workers=1, **kw):
    return bm.run_benchmark(bm.load_suite(suite), out, progress=False, figures=False, echo=None, workers=workers,
                            **kw)


def without_wall_times(out):
    lines = (out / "results.md").read_text().splitlines()
    return [ln.rsplit("|", 2)[0] if ln.startswith("| ") and "oracle@" in ln else ln for ln in lines]


def test_cli_embedded_ray_starts_and_stops(tmp_path):
    """`qcar benchmark --workers 2` starts a local Ray for the command and stops it afterwards."""
    assert not ray.is_initialized()
    suite = tmp_path / "s.yaml"
    suite.write_text("name: cli_ray\nenv: {episode_seconds: 1.5}\nseeds: 2\nscenarios: [paper_step]\n"
                     "agents: [passive, skyhook_onoff]\n")
    assert cli_main(["benchmark", "--suite", str(suite), "--out", str(tmp_path / "par"), "--workers", "2",
                     "--no-figures", "--no-progress"]) == 0
    assert not ray.is_initialized()
    assert cli_main(["benchmark", "--suite", str(suite), "--out", str(tmp_path / "seq"), "--no-figures",
                     "--no-progress"]) == 0
    assert (tmp_path / "par" / "results.csv").read_bytes() == (tmp_path / "seq" / "results.csv").read_bytes()


def test_bad_worker_values():
    with pytest.raises(ValueError, match="--workers must be >= 1"):
        distributed.check_workers(0, None)
    with pytest.raises(ValueError, match="--address must be"):
        distributed.check_workers(2, "not an address")


def test_identical_results_at_1_and_2_workers(tmp_path, ray_local):
    seq = run(tmp_path / "seq")
    par = run(tmp_path / "par", workers=2)
    assert (par.computed, par.reused) == (8, 0)
    assert (tmp_path / "par" / "results.csv").read_bytes() == (tmp_path / "seq" / "results.csv").read_bytes()
    # results.md too, but for the oracle solves' wall times (which differ between any two runs)
    assert without_wall_times(tmp_path / "par") == without_wall_times(tmp_path / "seq")
    # the oracle's per-seed solves (run as sub-tasks) are the same
    for sc in ("step", "noise"):
        a = seq.extras[sc]["oracle@bouc_wen"]["oracle"]
        b = par.extras[sc]["oracle@bouc_wen"]["oracle"]
        assert [r["voltages"] for r in a] == [r["voltages"] for r in b]
    # a re-run reuses every cell
    again = run(tmp_path / "par", workers=2)
    assert (again.computed, again.reused) == (0, 8)


def test_resume_after_interrupted_parallel_run(tmp_path, ray_local, monkeypatch):
    fresh = run(tmp_path / "fresh")
    real = bm.save_cell
    saved = []

    def interrupted(*a, **k):
        if saved:
            raise KeyboardInterrupt("simulated Ctrl-C")
        saved.append(1)
        return real(*a, **k)

    monkeypatch.setattr(bm, "save_cell", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "resumed", workers=2)
    assert len(list((tmp_path / "resumed" / "cells").glob("*.json"))) == 1
    assert not (tmp_path / "resumed" / "results.csv").exists()
    assert ray.is_initialized()  # a Ray the benchmark did not start is left running
    monkeypatch.setattr(bm, "save_cell", real)
    res = run(tmp_path / "resumed", workers=2)
    assert (res.computed, res.reused) == (7, 1)
    assert (tmp_path / "resumed" / "results.csv").read_bytes() == (tmp_path / "fresh" / "results.csv").read_bytes()
    assert res.config_hash == fresh.config_hash


def test_failing_task_retried_once_then_reported_by_cell_name(tmp_path, ray_local):
    once, always = tmp_path / "once.txt", tmp_path / "always.txt"
    suite = {**TINY, "plugins": ["ray_test_agents"], "scenarios": {"step": TINY["scenarios"]["step"]},
             "agents": ["passive", {"agent": "flaky", "label": "flaky_once", "params": {"marker": str(once)}},
                        {"agent": "flaky", "label": "flaky_always", "params": {"marker": str(always), "fails": 5}}]}
    with pytest.raises(bm.CellFailedError, match="flaky_always@bouc_wen__step") as err:
        run(tmp_path / "out", suite=suite, workers=2)
    assert list(err.value.failed) == ["flaky_always@bouc_wen__step"]
    assert "RuntimeError: flaky: try 2 of 5 failing" in err.value.failed["flaky_always@bouc_wen__step"]
    assert len(once.read_text().splitlines()) == 2  # failed, then the retry succeeded
    assert len(always.read_text().splitlines()) == 2  # the first try and one retry
    # the finished cells are kept
    names = sorted(p.stem for p in (tmp_path / "out" / "cells").glob("*.json"))
    assert names == ["flaky_once-bouc_wen__step", "passive-passive__step"]


# --------------------------------------------------------------------------- qcar sweep
def test_sweep_trials_are_run_folders_and_best_is_rl_zoo(tmp_path, ray_local):
    import yaml

    from agents import sweep as sw

    spec = sw.load_sweep({
        "algo": "ppo", "env": "QuarterCarMR-v0", "timesteps": 128, "eval_freq": 10**6, "trials": 2, "seeds": [0, 1],
        "fixed": {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1},
        "space": {"learning_rate": {"loguniform": [1e-4, 1e-3]}, "width": {"choice": [16, 32]}},
        "templates": {"policy_kwargs": "dict(net_arch=[{width}, {width}])"}})
    s = sw.sweep(spec, tmp_path / "sw", workers=2)
    assert len(s["trials"]) == 2 and all(t["error"] is None for t in s["trials"])
    for t in s["trials"]:
        for seed in (0, 1):
            run_dir = Path(t["folder"]) / f"seed_{seed}"
            meta = yaml.safe_load((run_dir / "metadata.json").read_text())
            assert (run_dir / "model.zip").exists() and meta["seed"] == seed and meta["algo"] == "ppo"
    best = yaml.safe_load((tmp_path / "sw" / "best.yaml").read_text())["QuarterCarMR-v0"]
    assert best["policy_kwargs"] == f"dict(net_arch=[{s['params']['width']}, {s['params']['width']}])"
    assert best["learning_rate"] == s["params"]["learning_rate"] and "width" not in best
    assert best["n_envs"] == 2 and best["env_kwargs"]  # the base entry with the trial's values
    with pytest.raises(ValueError, match="exists"):
        sw.sweep(spec, tmp_path / "sw", workers=2)


def test_sweep_space_errors_name_the_choices():
    from agents import sweep as sw

    base = {"algo": "ppo", "env": "QuarterCarMR-v0", "space": {"gamma": {"choice": [0.9, 0.99]}}}
    with pytest.raises(ValueError, match="valid keys"):
        sw.load_sweep({**base, "trails": 3})
    with pytest.raises(ValueError, match="choice"):
        sw.load_sweep({**base, "space": {"gamma": {"normal": [0, 1]}}})
    with pytest.raises(ValueError, match="does not sample"):
        sw.load_sweep({**base, "templates": {"policy_kwargs": "dict(net_arch=[{width}])"}})
    with pytest.raises(ValueError, match="ppo_auto"):
        sw.load_sweep("no_such_space")
    assert sw.load_sweep("ppo_auto").seeds == [0, 1]


# --------------------------------------------------------------------------- RLlib
@pytest.mark.parametrize("env_id", ["QuarterCarMR-v0", "QuarterCarMRAuto-v0"])
def test_rllib_ppo_trains_on_the_native_vector_env(env_id, ray_local):
    pytest.importorskip("ray.rllib.algorithms.ppo")
    import math

    from agents import rllib

    cfg = rllib.ppo_config(env_id, env_config={"normalized_action": True, "episode_seconds": 1.0},
                           num_env_runners=1, num_envs=8, rollout_length=100, minibatch_size=200, num_epochs=2)
    algo = cfg.build_algo()
    try:
        kinds = algo.env_runner_group.foreach_env_runner(lambda r: type(r.env.unwrapped).__name__,
                                                         local_env_runner=False)
        assert kinds == ["QuarterCarMRVectorEnv"]  # one batch env per runner, not 8 copies
        returns = []
        for _ in range(3):
            ret = algo.train()["env_runners"]["episode_return_mean"]
            returns.append(ret)
    finally:
        algo.stop()
    assert all(math.isfinite(r) for r in returns)
    assert returns[-1] != returns[0]
