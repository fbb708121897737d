"""The headroom setting: the ideal variable damper, the kernel's ISO 2631-1 W_k filter and its
reward, QuarterCarMRAuto-v0 and the clairvoyant optimum (``qcar_env.oracle``)."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qcar_env
from qcar_env import kernel as K
from qcar_env import metrics, oracle
from qcar_env.config import EnvConfig
from qcar_env.dampers import DAMPER_PRESETS, VariableParams, make_damper, response
from qcar_env.simulation import rollout

ISO_C = {"kind": "iso8608", "class": "C", "speed": 20.0}


# --------------------------------------------------------------------------- variable damper
def test_variable_response_is_c_of_u_times_velocity():
    d = VariableParams(c_min=300.0, c_max=4000.0)
    dt = 1e-3
    t = np.arange(2001) * dt
    x = 0.02 * np.sin(2 * np.pi * 1.5 * t) + 0.005 * np.sin(2 * np.pi * 7.0 * t)
    u = np.clip(2.5 + 2.5 * np.sin(2 * np.pi * 0.7 * t), 0.0, 5.0)
    f = response(d, x, u, dt)
    v = np.gradient(x, dt)  # the central differences response uses (one-sided at the ends)
    expected = (300.0 + 3700.0 * u / 5.0) * v
    np.testing.assert_allclose(f, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert d.damping(5.0) == 4000.0 and d.damping(0.0) == 300.0


def test_variable_damping_range_calibration():
    """The controllers' damping-range calibration recovers (c_min, c_max) of the ideal damper (to
    the central difference's sin(w dt)/(w dt) at its 200 samples a cycle: 1.6e-4)."""
    from agents.controllers import damping_range

    c0, c1 = damping_range({"model": "variable", "c_min": 250.0, "c_max": 3500.0}, 5.0)
    assert c0 == pytest.approx(250.0, rel=3e-4) and c1 == pytest.approx(3500.0, rel=3e-4)
    assert damping_range("variable", 2.5)[1] == pytest.approx(300.0 + 3700.0 / 2, rel=3e-4)


def test_variable_rejects_bad_ranges():
    with pytest.raises(ValueError, match="c_max"):
        VariableParams(c_min=500.0, c_max=100.0)
    with pytest.raises(ValueError, match="c_min"):
        VariableParams(c_min=float("nan"))
    with pytest.raises(ValueError, match=r"unknown key damper\.c_mid; valid keys: \['model', 'c_min', 'c_max'\]"):
        make_damper({"model": "variable", "c_mid": 1.0})


def test_constant_variable_damper_is_the_passive_suspension():
    """c_min = c_max = c_s on the passenger corner (whose MR damper replaces c_s) is the passive
    suspension of eq. (1) with that c_s."""
    common = dict(vehicle="passenger", road=ISO_C, duration=2.0, info_keys="all")
    var = qcar_env.simulate(3.0, damper={"model": "variable", "c_min": 1500.0, "c_max": 1500.0}, **common)
    pas = qcar_env.simulate(0.0, damper="passive", **common)
    for name in ("z_s", "z_u", "dz_s", "ddz_s", "tyre_force"):
        scale = np.abs(pas[name]).max()
        np.testing.assert_allclose(var[name], pas[name], rtol=0, atol=1e-9 * scale, err_msg=name)


def test_variable_damper_follows_the_current_driver():
    """With ``voltage_lag`` the force is c(u) ż at the applied (lagged) voltage u."""
    tr = qcar_env.simulate(5.0, vehicle="passenger", damper="variable", voltage_lag=66.7, road=ISO_C, duration=0.5, info_keys="all")
    d = VariableParams()
    np.testing.assert_allclose(tr.force, (d.c_min + (d.c_max - d.c_min) * tr.voltage / 5.0) * tr.dtravel,
                               rtol=1e-12, atol=1e-9)
    # the applied voltage rises as 5 (1 - exp(-eta t)) from 0
    np.testing.assert_allclose(tr.voltage, 5.0 * (1.0 - np.exp(-66.7 * tr.t)), rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["single", "vector"])
def test_variable_damper_steps_in_the_envs(kind):
    if kind == "single":
        env = gym.make("QuarterCarMR-v0", vehicle="passenger", damper="variable")
        env.reset(seed=3)
        for _ in range(50):
            obs, r, term, trunc, info = env.step([4.0])
        assert np.isfinite(obs).all() and not term
        assert info["force"] == pytest.approx(3260.0 * (info["dz_s"] - info["dz_u"]), rel=1e-12)  # c(4 V)
    else:
        venv = gym.make_vec("QuarterCarMR-v0", num_envs=3, vehicle="passenger", damper="variable")
        venv.reset(seed=3)
        for _ in range(50):
            obs, r, term, trunc, info = venv.step(np.full((3, 1), 4.0, dtype=np.float32))
        assert np.isfinite(obs).all() and not term.any()
        np.testing.assert_allclose(info["force"], 3260.0 * (info["dz_s"] - info["dz_u"]), rtol=1e-12)


# --------------------------------------------------------------------------- the W_k filter in the kernel
def _auto(**kw):
    return EnvConfig.from_dict(config="auto", **kw)


def test_kernel_wk_equals_metrics_on_the_record():
    """The kernel's a_w (sample by sample), its r.m.s. and the tyre-load r.m.s. equal
    ``metrics`` on the recorded trajectory; the reward is the documented formula."""
    cfg = _auto(info_keys="all")
    assert cfg.weighted  # (its reward weighs a_w)
    tr = rollout(cfg, lambda o: np.full(o.shape[0], 1.5), [0, 1], roads=[ISO_C, "bump"], duration=2.0)
    rw = cfg.reward
    for i in range(2):
        aw = metrics.wk_filter(tr.ddz_s[i], cfg.sim_dt)
        np.testing.assert_allclose(tr.a_w[i], aw, rtol=0, atol=1e-12 * np.abs(aw).max())
        m = metrics.summarize(tr.select(i), cfg.sim_dt, cfg.vehicle.static_load)
        assert tr.a_w_rms[i, -1] == pytest.approx(m["wk_rms_body_acceleration"], rel=1e-12)
        assert tr.tyre_load_rms[i, -1] == pytest.approx(m["rms_tyre_load_ratio"], rel=1e-12)
        rho = tr.tyre_force[i] / cfg.vehicle.static_load
        travel_ex = np.maximum(np.abs(tr.travel[i, cfg.n_substeps::cfg.n_substeps]) - rw.travel_limit, 0.0)
        per_step = lambda x: x[1:].reshape(-1, cfg.n_substeps).mean(axis=1)  # noqa: E731
        expected = -(rw.w_aw * per_step(aw**2) / rw.a_ref**2 + rw.w_tyre * per_step(rho**2) / rw.tyre_ref**2
                     + rw.w_travel * (travel_ex / rw.travel_limit) ** 2)
        np.testing.assert_allclose(tr.reward[i], expected, rtol=1e-10, atol=1e-12)


def test_wk_runs_only_where_used():
    assert not EnvConfig().weighted  # the default env: no W_k filter, its signals 0
    assert EnvConfig(info_keys=("a_w",)).weighted
    assert EnvConfig.from_dict(reward={"w_aw": 1.0}).weighted
    assert not EnvConfig.from_dict(info_keys="all").weighted  # "all" alone: the W_k signals are 0
    assert EnvConfig.from_dict(info_keys="all", reward={"w_tyre": 0.1}).weighted
    assert not EnvConfig.from_dict(info_keys="all", sim_dt=0.05, control_dt=0.1).weighted
    with pytest.raises(ValueError, match="sim_dt"):
        EnvConfig.from_dict(info_keys=["a_w"], sim_dt=0.05, control_dt=0.1)
    env = gym.make("QuarterCarMR-v0", info_keys="all")
    env.reset(seed=0)
    info = env.step([1.0])[4]
    assert info["a_w_rms"] == 0.0 and info["a_w"] == 0.0 and info["ddz_s"] != 0.0
    env = gym.make("QuarterCarMR-v0", info_keys=["a_w_rms"])
    env.reset(seed=0)
    assert env.step([1.0])[4]["a_w_rms"] > 0
    env = gym.make("QuarterCarMR-v0", info_keys=["z_s"], observation=["z_s", "ddz_s"])
    assert env.unwrapped._batch.wk is False


def test_wk_single_vector_and_simulate_agree():
    """The episode's a_w and tyre-load r.m.s. from gym.make, gym.make_vec and rollout are the
    same numbers."""
    cfg = _auto()
    u = np.linspace(0.0, 5.0, 150).astype(np.float32).astype(np.float64)  # (the vector env's float32 actions)
    from agents.headroom import OpenLoop

    policy = OpenLoop(u)
    policy.bind([], cfg)
    tr = rollout(cfg, policy, [5], duration=1.5)
    env = gym.make("QuarterCarMRAuto-v0", episode_seconds=1.5)
    env.reset(seed=5)
    for v in u:
        info = env.step([v])[4]
    assert info["a_w_rms"] == tr.a_w_rms[0, -1]
    assert info["tyre_load_rms"] == tr.tyre_load_rms[0, -1]
    venv = gym.make_vec("QuarterCarMRAuto-v0", num_envs=2, episode_seconds=1.5)
    venv.reset(seed=[5, 6])
    for v in u[:-1]:
        vinfo = venv.step(np.full((2, 1), v, dtype=np.float32))[4]
    *_, vinfo = venv.step(np.full((2, 1), u[-1], dtype=np.float32))
    # the last step truncated the episodes: autoreset is next-step, so the info is the final one
    assert vinfo["a_w_rms"][0] == tr.a_w_rms[0, -1]


# --------------------------------------------------------------------------- QuarterCarMRAuto-v0
def test_auto_env_is_registered_and_passes_the_checker():
    env = gym.make("QuarterCarMRAuto-v0")
    cfg = env.unwrapped.config
    assert cfg.vehicle.tyre_lift_off and cfg.damper == DAMPER_PRESETS["auto_mr"]
    assert cfg.voltage_lag == pytest.approx(1 / 0.015, rel=1e-3) and cfg.weighted
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    total = 0.0
    for _ in range(100):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        total += r
    assert np.isfinite(obs).all() and total < 0 and "tyre_lift_off" in info and info["a_w_rms"] > 0


def test_auto_mr_damper_is_vehicle_scale():
    """The shipped auto_mr damper: soft at 0 V, firm at 5 V (equivalent damping over 0.1-0.3 m/s
    piston speeds), inside a production damper's force envelope at 1 m/s."""
    from agents.controllers import damping_range

    d = make_damper("auto_mr")
    for speed in (0.1, 0.2, 0.3):
        f = 1.5
        amp = speed / (2 * np.pi * f)
        c0, c5 = damping_range(d, 5.0, amplitude=amp, frequency=f)
        assert c0 <= 600.0 and c5 >= 3000.0, (speed, c0, c5)
    amp = 1.0 / (2 * np.pi * 1.5)
    t = np.arange(0, 3 / 1.5, 1e-4)
    fmax = np.abs(response(d, amp * np.sin(2 * np.pi * 1.5 * t), 5.0, 1e-4)).max()
    assert fmax <= 4500.0


# --------------------------------------------------------------------------- the oracle
def test_oracle_beats_its_starts_and_replays_exactly():
    cfg = _auto(episode_seconds=0.6)
    res = oracle.solve(cfg, 0, ISO_C, starts=("zero", "mid"), maxiter=40)
    assert res.voltages.shape == (60,) and ((res.voltages >= 0) & (res.voltages <= 5.0)).all()
    assert res.tyre_load <= res.tyre_limit
    ev = oracle.Evaluator(cfg, 0, ISO_C)
    for v in (0.0, 2.5, 5.0):
        aw, tl = ev(np.full(60, v))
        if tl <= res.tyre_limit:
            assert res.a_w <= aw
    for s in res.starts:
        assert {"start", "a_w", "tyre_load", "iterations", "message", "converged"} <= set(s)
    kept = [s for s in res.starts if s["start"] == res.chosen]
    assert len(kept) == 1 and kept[0]["a_w"] == res.a_w and res.converged == kept[0]["converged"]
    # the sequence replayed through gym.make reproduces its a_w
    env = gym.make("QuarterCarMRAuto-v0", episode_seconds=0.6, road=ISO_C)
    env.reset(seed=0)
    for v in res.voltages:
        info = env.step([v])[4]
    assert info["a_w_rms"] == pytest.approx(res.a_w, rel=1e-9)
    assert info["tyre_load_rms"] == pytest.approx(res.tyre_load, rel=1e-9)


def test_oracle_gradient_matches_central_differences():
    """The forward differences the optimiser uses agree with central differences of the same
    batched rollouts (the objective is smooth enough at this step)."""
    cfg = _auto(episode_seconds=0.3)
    ev = oracle.Evaluator(cfg, 1, ISO_C)
    u = np.full(30, 2.0)
    h = 1e-4
    idx = [0, 7, 15, 29]
    U = np.repeat(u[None], 1 + 2 * len(idx), axis=0)
    for m, k in enumerate(idx):
        U[1 + 2 * m, k] += h
        U[2 + 2 * m, k] -= h
    aw, _ = ev(U)
    fwd = (aw[1::2] - aw[0]) / h
    cen = (aw[1::2] - aw[2::2]) / (2 * h)
    np.testing.assert_allclose(fwd, cen, rtol=2e-2, atol=1e-6 * np.abs(cen).max())
    assert np.abs(cen).max() > 0


def test_oracle_rejects_bad_input():
    cfg = _auto(episode_seconds=0.1)
    with pytest.raises(ValueError, match="unknown start"):
        oracle.solve(cfg, 0, ISO_C, starts=("nope",))
    with pytest.raises(ValueError, match="tyre_limit"):
        oracle.solve(cfg, 0, ISO_C, tyre_limit=-1.0)
    with pytest.raises(ValueError, match="10 values"):
        oracle.Evaluator(cfg, 0, ISO_C)(np.zeros(3))


def test_oracle_forward_differences_equal_full_rollouts():
    """The grouped forward differences (each group started from the nominal rollout's state)
    equal full rollouts of the perturbed sequences bit for bit."""
    cfg = _auto(episode_seconds=0.25)
    ev = oracle.Evaluator(cfg, 2, ISO_C)
    rng = np.random.default_rng(0)
    u = rng.uniform(0, 5, 25)
    h = np.where(u + 1e-3 <= 5.0, 1e-3, -1e-3)
    aw, tl = ev.forward_differences(u, h, group=8)
    U = np.repeat(u[None], 26, axis=0)
    U[np.arange(1, 26), np.arange(25)] += h
    aw_full, tl_full = ev(U)
    np.testing.assert_array_equal(aw, aw_full)
    np.testing.assert_array_equal(tl, tl_full)


def test_sb3_adapter_refuses_wk_signals_the_env_does_not_compute():
    from qcar_env.sb3 import SB3VecEnv

    with pytest.raises(ValueError, match="W_k signals"):
        SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2), info_keys=["z_s", "a_w_rms"])
    venv = SB3VecEnv(gym.make_vec("QuarterCarMRAuto-v0", num_envs=2, road=ISO_C), info_keys=["a_w_rms"])
    venv.reset()
    _, _, _, infos = venv.step(np.full((2, 1), 1.0, dtype=np.float32))
    assert infos[0]["a_w_rms"] > 0


def test_wk_without_static_load():
    """g = 0 (no static tyre load): the tyre load ratio is 0, the W_k filter runs as ever."""
    tr = qcar_env.simulate(1.0, vehicle={"preset": "eshkabilov", "g": 0.0}, road=ISO_C, duration=0.5,
                           info_keys=["a_w_rms", "tyre_load_rms"])
    assert np.isfinite(tr.a_w_rms).all() and tr.a_w_rms[-1] > 0 and not tr.tyre_load_rms.any()
    assert not tr.terminated
