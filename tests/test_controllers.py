"""Tests for agents.controllers: switching logic on hand-made states, voltage mappings, the
kernel-derived linear model and LQR, gains/YAML handling and the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents import controllers as ctl
from agents.controllers import make_agent
from qcar_env.config import EnvConfig

ALL_OBS = ["z_s", "dz_s", "z_u", "dz_u", "ddz_s", "travel", "dtravel", "voltage", "road", "force"]


def bound(name: str, cfg: EnvConfig | None = None, **gains):
    cfg = cfg or EnvConfig.from_dict(observation=ALL_OBS)
    agent = make_agent(name, **gains)
    agent.bind(list(cfg.observation), cfg)
    agent.reset(1)
    return agent


def obs(rows: list[dict[str, float]], names=ALL_OBS) -> np.ndarray:
    """One observation row per dict (unnamed signals 0)."""
    out = np.zeros((len(rows), len(names)), dtype=np.float32)
    for i, r in enumerate(rows):
        for k, v in r.items():
            out[i, names.index(k)] = v
    return out


# --------------------------------------------------------------------------- on-off laws
def test_skyhook_onoff_switching():
    a = bound("skyhook_onoff")
    o = obs([{"dz_s": 1, "dtravel": 1}, {"dz_s": 1, "dtravel": -1}, {"dz_s": -1, "dtravel": -1},
             {"dz_s": -1, "dtravel": 1}, {"dz_s": 0, "dtravel": 1}])
    np.testing.assert_array_equal(a.act(o), [5.0, 0.0, 5.0, 0.0, 5.0])  # high iff dz_s*dz_def >= 0


def test_skyhook_onoff_levels_and_normalized_action():
    a = bound("skyhook_onoff", v_low=1.0, v_high=4.0)
    np.testing.assert_array_equal(a.act(obs([{"dz_s": 1, "dtravel": 1}, {"dz_s": 1, "dtravel": -1}])), [4.0, 1.0])
    cfg = EnvConfig.from_dict(observation=ALL_OBS, normalized_action=True)
    a = bound("skyhook_onoff", cfg)
    np.testing.assert_array_equal(a.act(obs([{"dz_s": 1, "dtravel": 1}, {"dz_s": 1, "dtravel": -1}])), [1.0, -1.0])


def test_groundhook_switching():
    a = bound("groundhook")
    o = obs([{"dz_u": -1, "dtravel": 1}, {"dz_u": 1, "dtravel": 1}, {"dz_u": 1, "dtravel": -1},
             {"dz_u": -1, "dtravel": -1}])
    np.testing.assert_array_equal(a.act(o), [5.0, 0.0, 5.0, 0.0])  # high iff -dz_u*dz_def >= 0


def test_add_switching():
    a = bound("add")
    o = obs([{"ddz_s": 2, "dtravel": 1}, {"ddz_s": 2, "dtravel": -1}, {"ddz_s": -2, "dtravel": -1},
             {"ddz_s": 0, "dtravel": 1}, {"ddz_s": -2, "dtravel": 1, "dz_s": 5}])
    np.testing.assert_array_equal(a.act(o), [5.0, 0.0, 5.0, 0.0, 0.0])  # high iff ddz_s*dz_def > 0


def test_sh_add_both_branches():
    a = bound("sh_add", crossover_hz=1.5)
    alpha = 1.0 / (2 * math.pi * 1.5)
    # skyhook branch (dz_s^2 > alpha^2 ddz_s^2): follows dz_s*dz_def, ignores ddz_s
    sky = [{"dz_s": 1.0, "ddz_s": -1.0, "dtravel": 1.0}, {"dz_s": 1.0, "ddz_s": 1.0, "dtravel": -1.0}]
    # ADD branch (dz_s^2 <= alpha^2 ddz_s^2): follows ddz_s*dz_def, ignores dz_s
    add = [{"dz_s": -0.01, "ddz_s": 1.0, "dtravel": 1.0}, {"dz_s": 0.01, "ddz_s": -1.0, "dtravel": 1.0}]
    for r in sky:
        assert r["dz_s"] ** 2 > alpha**2 * r["ddz_s"] ** 2
    for r in add:
        assert r["dz_s"] ** 2 <= alpha**2 * r["ddz_s"] ** 2
    np.testing.assert_array_equal(a.act(obs(sky + add)), [5.0, 0.0, 5.0, 0.0])


def test_sprung_wiring_uses_body_velocity_as_damper_velocity():
    cfg = EnvConfig.from_dict(observation=ALL_OBS, damper_input="sprung")
    a = make_agent("groundhook")
    assert a.signals_for(cfg) == ("dz_u", "dz_s")
    a.bind(ALL_OBS, cfg)
    # dtravel is ignored: the damper is driven by dz_s
    np.testing.assert_array_equal(a.act(obs([{"dz_u": -1, "dz_s": 1, "dtravel": -1}])), [5.0])


# --------------------------------------------------------------------------- continuous laws
def test_damping_range_bouc_wen_matches_viscous_coefficients():
    c_min, c_max = ctl.damping_range("bouc_wen", 5.0)
    # small strokes: the hysteretic element is a spring, the dissipation is C0(u) = 4400 + 442 u
    assert c_min == pytest.approx(4400.0, rel=0.01)
    assert c_max == pytest.approx(4400.0 + 5 * 442.0, rel=0.01)
    assert ctl.damping_range("passive", 5.0) == (0.0, 0.0)


def test_skyhook_continuous_mapping():
    a = bound("skyhook_continuous", c_sky=10000.0)
    c_mid = 0.5 * (a.c_min + a.c_max)
    dtr = 10000.0 / c_mid  # c_sky*dz_s/dz_def = c_mid for dz_s = 1
    o = obs([{"dz_s": 1, "dtravel": dtr}, {"dz_s": 1, "dtravel": -1}, {"dz_s": 1, "dtravel": 0.1},
             {"dz_s": 1, "dtravel": 100.0}, {"dz_s": -1, "dtravel": -dtr}])
    v = a.act(o)
    assert v[0] == pytest.approx(2.5, abs=1e-3)
    assert v[1] == 0.0  # dz_s*dz_def <= 0 -> c_min -> 0 V
    assert v[2] == 5.0  # c >= c_max saturates
    assert v[3] == 0.0  # c <= c_min
    assert v[4] == pytest.approx(2.5, abs=1e-3)
    # default c_sky from the vehicle: 2*0.7*sqrt(k_s m_s)
    b = bound("skyhook_continuous")
    assert b.c_sky == pytest.approx(1.4 * math.sqrt(80000.0 * 2500.0))


def test_hybrid_law():
    a = bound("hybrid", alpha=0.5)
    G = a.c_min + a.c_max  # both branches active with dz_s = -dz_u = dz_def/2 -> c = G/2 = mid
    a = bound("hybrid", alpha=0.5, gain=G)
    o = obs([{"dz_s": 0.5, "dz_u": -0.5, "dtravel": 1.0},     # both: F = G*0.5*(0.5+0.5)
             {"dz_s": -1.0, "dz_u": 1.0, "dtravel": -2.0},    # both, negative: F = -G -> c = G/2
             {"dz_s": 1.0, "dz_u": 2.0, "dtravel": -1.0}])    # sky inactive, gnd: F = 0.5 G (-2)
    v = a.act(o)
    assert v[0] == pytest.approx(2.5, abs=1e-3)
    assert v[1] == pytest.approx(2.5, abs=1e-3)
    assert v[2] == 5.0  # c = G*0.5*2/1 = G > c_max
    # alpha = 1: skyhook_continuous with c_sky = G; alpha = 0: groundhook only
    rng = np.random.default_rng(1)
    o = obs([{"dz_s": x, "dz_u": y, "dtravel": x - y} for x, y in rng.normal(size=(50, 2))])
    np.testing.assert_allclose(bound("hybrid", alpha=1.0, gain=8000.0).act(o),
                               bound("skyhook_continuous", c_sky=8000.0).act(o))
    g = bound("hybrid", alpha=0.0, gain=8000.0).act(o)
    dz_u, dtr = o[:, 3], o[:, 6]
    assert np.all(g[(-dz_u * dtr) <= 0] == 0.0)


def test_pid_reduces_to_skyhook_and_integrates():
    rng = np.random.default_rng(0)
    o = obs([{"dz_s": x, "ddz_s": 3 * y, "dtravel": z} for x, y, z in rng.normal(size=(40, 3))])
    p = bound("pid", kp=9000.0, ki=0.0, kd=0.0)
    np.testing.assert_allclose(p.act(o), bound("skyhook_continuous", c_sky=9000.0).act(o))
    # integral action: e = -dz_s = 0.1 for 10 steps of 0.01 s -> I = 0.01 m, U = ki I = 1000 N (up)
    p = bound("pid", kp=0.0, ki=1e5, kd=0.0, tau_i=None, i_limit=1.0)
    p.reset(2)
    for _ in range(9):
        p.act(obs([{"dz_s": -0.1, "dtravel": -0.1}, {"dz_s": -0.1, "dtravel": 0.1}]))
    v = p.act(obs([{"dz_s": -0.1, "dtravel": -0.1}, {"dz_s": -0.1, "dtravel": 0.1}]))
    assert p._i == pytest.approx([0.01, 0.01])
    # wanted damper force F = -U = -1000 N: possible while compressing (dz_def < 0), c = 1e4 > c_max
    np.testing.assert_array_equal(v, [5.0, 0.0])
    p.reset(2)
    assert np.all(p._i == 0.0)
    # clamp
    p = bound("pid", kp=0.0, ki=1e5, tau_i=None, i_limit=0.002)
    p.reset(1)
    for _ in range(20):
        p.act(obs([{"dz_s": -0.1}]))
    assert p._i[0] == pytest.approx(0.002)
    # derivative on the measured acceleration: kd*(-ddz_s)
    p = bound("pid", kp=0.0, ki=0.0, kd=1000.0)
    c_mid = 0.5 * (p.c_min + p.c_max)
    # U = -kd*ddz_s = -1000*ddz_s; F = 1000*ddz_s; c = F/dz_def
    v = p.act(obs([{"ddz_s": c_mid / 1000.0, "dtravel": 1.0}, {"ddz_s": -1.0, "dtravel": 1.0}]))
    assert v[0] == pytest.approx(2.5, abs=1e-3)
    assert v[1] == 0.0


# --------------------------------------------------------------------------- clipped optimal / LQR
def test_kernel_linearisation_matches_eq1():
    v = EnvConfig().vehicle
    ms, mu, ks, ku, cs, cu = v.m_s, v.m_u, v.k_s, v.k_u, v.c_s, v.c_u
    A = np.array([
        [0, 0, 1, 0],
        [0, 0, 0, 1],
        [-ks / ms, ks / ms, -cs / ms, cs / ms],
        [ks / mu, -(ks + ku) / mu, cs / mu, -(cs + cu) / mu],
    ])
    lin = ctl.linearize(v)
    np.testing.assert_allclose(lin["A"], A, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(lin["B"], [0, 0, 1 / ms, -1 / mu], rtol=1e-9)
    np.testing.assert_allclose(lin["Gr"], [0, 0, 0, ku / mu], rtol=1e-7)
    np.testing.assert_allclose(lin["Gdr"], [0, 0, 0, cu / mu], rtol=1e-7)


@pytest.mark.parametrize("vehicle", ["eshkabilov", "passenger"])
def test_lqr_gain_is_stabilising(vehicle):
    cfg = EnvConfig.from_dict(vehicle=vehicle)
    g = ctl.ClippedOptimalGains()
    out = ctl.lqr_gain(cfg.vehicle, g.q_acc, g.q_travel, g.q_tyre, g.q_vel, g.r_force, cfg)
    eig = np.linalg.eigvals(out["closed_loop"])
    assert np.all(eig.real < 0)
    assert out["K"].shape == (4,)


def test_clipped_optimal_force_rule():
    a = bound("clipped_optimal")
    base = obs([{"travel": 0.01, "z_u": 0.003, "road": 0.001, "dz_s": 0.2, "dz_u": -0.3}] * 4)
    f_c = a.desired_force(base)
    assert abs(f_c[0]) > 1.0
    o = base.copy()
    o[:, ALL_OBS.index("force")] = [0.5 * f_c[0], 2.0 * f_c[0], -f_c[0], 0.0]
    np.testing.assert_array_equal(a.act(o), [5.0, 0.0, 0.0, 0.0])  # v_max H((f_c - f) f)
    # desired force f_c = K xi with xi = [travel, z_u - r, dz_s, dz_u]
    xi = np.array([0.01, 0.002, 0.2, -0.3])
    assert f_c[0] == pytest.approx(float(a.K @ xi), rel=1e-5)
    assert set(a.signals) == {"travel", "z_u", "road", "dz_s", "dz_u", "force"}


# --------------------------------------------------------------------------- interface, registry, gains
def test_bind_missing_signal_names_it():
    cfg = EnvConfig()  # default observation has no force / road
    with pytest.raises(ValueError, match="'road'"):
        make_agent("clipped_optimal").bind(list(cfg.observation), cfg)
    with pytest.raises(RuntimeError):
        make_agent("add").act(np.zeros((1, 8)))


def test_fixed_voltage_names():
    for name, v in [("fixed_0v", 0.0), ("fixed_5v", 5.0), ("fixed_2.5v", 2.5), ("fixed_.5v", 0.5)]:
        a = bound(name)
        assert a.name == name
        np.testing.assert_array_equal(a.act(np.zeros((3, len(ALL_OBS)))), [v] * 3)
    with pytest.raises(ValueError, match="outside"):
        bound("fixed_7v")
    a = bound("passive")
    assert a.damper == "passive" and a.signals == ()


def test_unknown_agent_and_gain():
    with pytest.raises(ValueError, match="valid agents:.*skyhook_onoff"):
        make_agent("skyhook_of")
    with pytest.raises(ValueError, match="valid keys:.*c_sky"):
        make_agent("skyhook_continuous", c_sky_gain=1.0)


def test_gains_yaml(tmp_path, monkeypatch):
    f = tmp_path / "gains.yaml"
    f.write_text("sh_add: {crossover_hz: 3.0}\nskyhook_continuous: {zeta_sky: 1.0}\n")
    monkeypatch.setattr(ctl, "GAINS_FILE", f)
    assert make_agent("sh_add").gains.crossover_hz == 3.0
    assert make_agent("sh_add", crossover_hz=2.0).gains.crossover_hz == 2.0  # overrides win
    f.write_text("sh_add: {crossover: 3.0}\n")
    with pytest.raises(ValueError, match="valid keys:.*crossover_hz"):
        make_agent("sh_add")
    f.write_text("skyhok: {v_low: 1}\n")
    with pytest.raises(ValueError, match="unknown agents"):
        make_agent("add")


def test_shipped_gains_file_is_valid():
    data = ctl.load_gains()
    for name in data:
        make_agent(name)  # every key valid


def test_register_agent_hook():
    class Dummy:
        signals = ("dz_s",)

        def bind(self, obs_names, cfg):
            self.i = list(obs_names).index("dz_s")

        def reset(self, n):
            pass

        def act(self, o):
            return np.full(o.shape[0], 1.0)

    ctl.register_agent("dummy_test_agent", lambda **kw: Dummy())
    try:
        assert isinstance(make_agent("dummy_test_agent"), Dummy)
        assert "dummy_test_agent" in ctl.agent_names()
        with pytest.raises(ValueError, match="already registered"):
            ctl.register_agent("dummy_test_agent", lambda **kw: Dummy())
    finally:
        ctl._REGISTRY.pop("dummy_test_agent", None)


def test_controller_drives_env_and_rollout():
    import gymnasium as gym

    import qcar_env  # noqa: F401
    from qcar_env.simulation import rollout

    cfg = EnvConfig.from_dict(observation=ALL_OBS, road="paper_step", episode_seconds=1.0)
    a = make_agent("clipped_optimal")
    a.bind(list(cfg.observation), cfg)
    traj = rollout(cfg, a, [0, 1], duration=1.0)
    assert np.all(np.isfinite(traj.z_s))
    assert set(np.unique(traj.voltage_cmd)) <= {0.0, 5.0}
    env = gym.make("QuarterCarMR-v0", road="paper_step", observation=ALL_OBS)
    o, _ = env.reset(seed=0)
    s = make_agent("skyhook_onoff")
    s.bind(env.unwrapped.obs_names, env.unwrapped.config)
    s.reset(1)
    for _ in range(5):
        o, r, term, trunc, _ = env.step(s.act(o[None]).astype(np.float32))
        assert np.isfinite(r) and not term
    env.close()
