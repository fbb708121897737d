"""Receding-horizon control with preview (``qcar_env.mpc``, row ``mpc_preview``) and the
adaptive PID row."""

from __future__ import annotations

import numpy as np
import pytest

from qcar_env.config import EnvConfig
from qcar_env.oracle import episode_metrics

ROAD = {"kind": "iso8608", "class": "C", "speed": 20.0}
CFG = EnvConfig.from_dict(config="auto", episode_seconds=1.5)


def test_shadow_model_is_the_plant_and_plans_do_not_raise_the_window_cost():
    from qcar_env.mpc import RecedingHorizon

    m = RecedingHorizon(CFG, [1000, 1001], [ROAD, ROAD], horizon=20, replan_every=2, maxiter=5)
    U = []
    for k in range(CFG.max_episode_steps):
        if k == 60:  # a plan from the current state never costs more than its warm start
            before = m._costs(m._plan)[0]
            m.plan()
            assert np.all(m._costs(m._plan)[0] <= before + 1e-12) and np.any(m._costs(m._plan)[0] < before)
            m._plan = np.roll(m._plan, 0)
        U.append(m.act())
    U = np.array(U).T
    # replaying the applied voltages through the env gives the shadow's a_w exactly
    from qcar_env import kernel as K
    for i, s in enumerate((1000, 1001)):
        aw, _ = episode_metrics(CFG, s, U[i], ROAD)
        assert aw == pytest.approx(float(np.sqrt(m.shadow.W[K.S_AW2, i] / (1 + 10 * CFG.max_episode_steps))), rel=1e-12)


def test_mpc_preview_row_beats_constant_voltages_and_reports_its_cost(tmp_path):
    from agents.benchmark import load_suite, run_benchmark

    suite = load_suite({"name": "mpc_smoke", "env": {"config": "auto", "episode_seconds": 3.0},
                        "scenarios": {"iso_C": ROAD}, "seeds": 2,
                        "agents": ["passive", "fixed_0v", "fixed_1v", "fixed_2v",
                                   {"agent": "mpc_preview", "params": {"horizon": 0.3, "points": 3, "maxiter": 6}}]})
    result = run_benchmark(suite, tmp_path / "out", progress=False, figures=False)
    aw, ret = {}, {}
    for r in result.rows:
        aw.setdefault(r["agent"], []).append(r["wk_rms_body_acceleration"])
        ret.setdefault(r["agent"], []).append(r["return"])
    aw = {k: np.mean(v) for k, v in aw.items()}
    ret = {k: np.mean(v) for k, v in ret.items()}
    others = ("fixed_0v", "fixed_1v", "fixed_2v", "passive")
    assert ret["mpc_preview"] > max(ret[k] for k in others)  # the cost it minimises: the env's reward
    assert aw["mpc_preview"] < min(aw[k] for k in others)
    import json

    cell = json.loads(next((tmp_path / "out" / "cells").glob("mpc_preview*.json")).read_text())
    report = cell["extra"]["mpc_preview"]
    assert report["plans"] == 150 and report["ms_per_step_per_car"] > 0


def test_mpc_preview_needs_a_preview_that_reaches_its_window():
    from agents.controllers import make_agent

    agent = make_agent("mpc_preview", horizon=0.5)
    assert agent.preview[-1] == 0.5 and len(agent.preview) == 10
    with pytest.raises(ValueError, match="reaches beyond"):
        agent.bind([], EnvConfig.from_dict(config="auto", preview=[0.1]))
    with pytest.raises(ValueError, match="replan_every"):
        make_agent("mpc_preview", replan_every=0)


def test_adaptive_pid_without_adaptation_is_pid_and_its_gains_stay_bounded():
    from agents.controllers import make_agent
    from qcar_env.simulation import rollout

    cfg = EnvConfig.from_dict(config="auto", observation=["dz_s", "ddz_s", "travel", "dtravel", "voltage"])
    gains = dict(kp=10000.0, ki=2500.0, kd=300.0)
    pid = make_agent("pid", **gains)
    frozen = make_agent("adaptive_pid", gamma=0.0, **gains)
    for a in (pid, frozen):
        a.bind(cfg.obs_names, cfg)
    t1 = rollout(cfg, pid, [3, 4], roads=[ROAD] * 2)
    t2 = rollout(cfg, frozen, [3, 4], roads=[ROAD] * 2)
    np.testing.assert_array_equal(t1.voltage_cmd, t2.voltage_cmd)
    adaptive = make_agent("adaptive_pid", gamma=3.0, sigma=0.1, g_max=4.0, **gains)
    adaptive.bind(cfg.obs_names, cfg)
    t3 = rollout(cfg, adaptive, [3, 4], roads=[ROAD] * 2)
    g = adaptive.relative_gains
    assert not np.array_equal(t3.voltage_cmd, t1.voltage_cmd)
    assert np.all((g >= 0.1) & (g <= 4.0)) and not np.allclose(g, 1.0)
    with pytest.raises(ValueError, match="g_min"):
        make_agent("adaptive_pid", g_min=2.0).bind(cfg.obs_names, cfg)
