"""QuarterCarMR-v0 as a Gymnasium env: checkers, spaces, seeding, pickling, bad input."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qcar_env
from qcar_env import kernel as K
from qcar_env.config import DEFAULT_INFO_KEYS, INFO_SIGNALS, canonical_info_keys
from qcar_env.env import QuarterCarMREnv, info_builder

INFO_KEYS = {"t", "z_s", "z_u", "dz_s", "dz_u", "ddz_s", "road", "force", "voltage"}


def _messages(record) -> list[str]:
    return [str(w.message) for w in record]


@pytest.fixture(autouse=True)
def _headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def test_gymnasium_check_env_default_has_only_the_volts_warning():
    env = gym.make("QuarterCarMR-v0", render_mode="rgb_array").unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    msgs = _messages(rec)
    assert len(msgs) == 1, msgs
    assert "symmetric and normalized space" in msgs[0]


def test_gymnasium_check_env_normalized_has_no_warning():
    env = gym.make("QuarterCarMR-v0", render_mode="rgb_array", normalized_action=True).unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    assert _messages(rec) == []


def test_sb3_check_env_normalized_has_no_warning():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_check_env(QuarterCarMREnv(normalized_action=True), warn=True)
    assert _messages(rec) == []


def test_spaces_and_registration():
    env = gym.make("QuarterCarMR-v0")
    # no wrappers: the env keeps its own time limit (episode_seconds), which its spec states, and reset order
    assert env.unwrapped is env and env.spec.max_episode_steps == 1000
    assert gym.spec("QuarterCarMR-v0").max_episode_steps is None  # (a registered one would add a TimeLimit)
    assert env.action_space == gym.spaces.Box(0.0, 5.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float32
    assert np.isfinite(env.observation_space.low).all() and np.isfinite(env.observation_space.high).all()
    assert env.unwrapped.obs_names == ("z_s", "dz_s", "z_u", "dz_u", "ddz_s", "travel", "dtravel", "voltage")
    assert env.metadata["render_fps"] == 100
    spencer = gym.make("QuarterCarMRSpencer-v0")
    assert spencer.action_space.high[0] == pytest.approx(2.25)
    assert "force" in spencer.unwrapped.obs_names


def test_time_limit_is_truncation_not_termination():
    env = gym.make("QuarterCarMR-v0", road="paper_sine_2.1", info_keys=["t"])
    env.reset(seed=0)
    for k in range(1000):
        obs, reward, terminated, truncated, info = env.step(np.array([2.0], np.float32))
        assert not terminated
        assert truncated == (k == 999)
        assert env.observation_space.contains(obs)
    assert info["t"] == pytest.approx(10.0)


def test_episode_seconds_is_the_time_limit_through_gym_make():
    """gym.make adds no TimeLimit: a longer episode_seconds is not cut at 1000 steps; a
    max_episode_steps given to gym.make still adds one, and truncates, not terminates."""
    env = gym.make("QuarterCarMR-v0", road="flat", episode_seconds=12.5, info_keys=["t"])
    env.reset(seed=0)
    flags = [env.step(np.array([1.0], np.float32))[2:4] for _ in range(1250)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    short = gym.make("QuarterCarMR-v0", road="flat", max_episode_steps=7)
    assert isinstance(short, gym.wrappers.TimeLimit)
    short.reset(seed=0)
    assert [short.step(np.array([1.0], np.float32))[2:4] for _ in range(7)][-1] == (False, True)


def test_step_or_render_before_reset_raises_reset_needed():
    """OrderEnforcing's contract, kept by the env itself (gym.make adds no wrapper)."""
    for env in (gym.make("QuarterCarMR-v0", render_mode="rgb_array"), QuarterCarMREnv(render_mode="rgb_array")):
        with pytest.raises(gym.error.ResetNeeded):
            env.step(np.array([1.0], np.float32))
        with pytest.raises(gym.error.ResetNeeded):
            env.render()
        env.reset(seed=0)
        env.step(np.array([1.0], np.float32))
        assert env.render().ndim == 3
        env.close()
    # a copy of an env that was never reset is not started either
    with pytest.raises(gym.error.ResetNeeded):
        pickle.loads(pickle.dumps(QuarterCarMREnv())).step(np.array([1.0], np.float32))


def test_passive_env_checker_on_request_finds_nothing():
    env = gym.make("QuarterCarMR-v0", disable_env_checker=False)
    assert isinstance(env, gym.wrappers.PassiveEnvChecker)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        env.reset(seed=0)
        for _ in range(3):
            env.step(env.action_space.sample())
    assert _messages(rec) == []


def test_info_keys_units_and_observation_match_signals():
    env = QuarterCarMREnv(road="paper_step", damper="dahl", info_keys="all")
    obs, info = env.reset(seed=0)
    assert INFO_KEYS <= set(info) and "road_spec" in info
    for _ in range(150):
        obs, reward, terminated, truncated, info = env.step(np.array([5.0], np.float32))
    assert INFO_KEYS <= set(info)
    assert info["t"] == pytest.approx(1.5)
    assert info["voltage"] == 5.0
    np.testing.assert_allclose(obs, np.float32([info["z_s"], info["dz_s"], info["z_u"], info["dz_u"], info["ddz_s"],
                                                info["z_s"] - info["z_u"], info["dz_s"] - info["dz_u"], 5.0]),
                               rtol=1e-6, atol=1e-7)
    assert info["road"] == pytest.approx(0.075)  # the step has risen


def test_info_keys_select_the_info_and_keep_its_values(tmp_path):
    keys = ("t", "ddz_s", "e_mr", "tyre_lift_off")
    full, some, none, default = (QuarterCarMREnv(damper="dahl", **kw) for kw in
                                 ({"info_keys": "all"}, {"info_keys": keys}, {"info_keys": ()}, {}))
    # the default: the signals a step must report and the dynamic tyre force, in the order every
    # env reports its keys
    assert full.config.info_keys is None and default.config.info_keys == DEFAULT_INFO_KEYS
    assert DEFAULT_INFO_KEYS == ("z_s", "dz_s", "z_u", "dz_u", "ddz_s", "voltage", "road", "force", "tyre_force", "t")
    assert DEFAULT_INFO_KEYS == tuple(k for k in INFO_SIGNALS if k in DEFAULT_INFO_KEYS)
    # an energy integral reported: the kernel's full loop; none: the lean loop, the same values
    assert (full._batch.lean, some._batch.lean, none._batch.lean, default._batch.lean) == (False, False, True, True)
    assert set(default.reset(seed=4)[1]) == {*DEFAULT_INFO_KEYS, "road_spec"}
    infos = [env.reset(seed=4)[1] for env in (full, some, none)]
    assert set(infos[1]) == {*keys, "road_spec"} and set(infos[2]) == {"road_spec"}
    actions = np.random.default_rng(0).uniform(0, 5, (30, 1)).astype(np.float32)
    for a in actions:
        (o1, r1, *_, i1), (o2, r2, *_, i2), (o3, r3, *_, i3), (o4, r4, *_, i4) = (
            env.step(a) for env in (full, some, none, default))
        assert np.array_equal(o1, o4) and r1 == r4 and i4 == {k: i1[k] for k in DEFAULT_INFO_KEYS}
        assert np.array_equal(o1, o2) and np.array_equal(o1, o3) and r1 == r2 == r3
        assert i2 == {k: i1[k] for k in keys} and i3 == {}
        assert type(i2["tyre_lift_off"]) is bool and type(i2["t"]) is float
    assert i1["e_mr"] > 0.0 and i1["e_road"] != 0.0  # the full loop integrates the energies
    # an env argument like the others: YAML, to_dict and errors naming the valid keys
    path = tmp_path / "lean.yaml"
    path.write_text("info_keys: [z_s, force]\n")
    env = QuarterCarMREnv(config=str(path))
    assert env.config.info_keys == ("z_s", "force") and env.config.to_dict()["info_keys"] == ["z_s", "force"]
    assert set(env.reset(seed=0)[1]) == {"z_s", "force", "road_spec"}
    path.write_text("info_keys: all\n")
    assert qcar_env.EnvConfig.from_dict(config=str(path)).info_keys is None  # every key
    assert qcar_env.EnvConfig(info_keys="all").info_keys is None
    with pytest.raises(ValueError, match="unknown info key 'zs'.*'z_s'"):
        QuarterCarMREnv(info_keys=["zs"])
    with pytest.raises(ValueError, match="twice"):
        QuarterCarMREnv(info_keys=["t", "t"])
    for bad in (5, True, {"t": 1}):
        with pytest.raises(ValueError, match="list of names"):
            QuarterCarMREnv(info_keys=bad)
    assert qcar_env.EnvConfig(info_keys=["t"]).info_keys == ("t",)
    # kept in the order every env reports its keys (kernel signals, then the lift-off flag)
    cfg = qcar_env.EnvConfig(info_keys=["tyre_lift_off", "force", "z_s"])
    assert cfg.info_keys == ("z_s", "force", "tyre_lift_off") and qcar_env.EnvConfig.from_dict(cfg.to_dict()) == cfg
    assert canonical_info_keys(k for k in ("force", "z_s")) == ("z_s", "force")  # any iterable, once
    # one key of each kind: a single signal, and the lift-off flag alone
    for keys in (["voltage"], ["tyre_lift_off"]):
        env = QuarterCarMREnv(info_keys=keys)
        env.reset(seed=1)
        *_, info = env.step(np.array([3.0], np.float32))
        assert list(info) == keys
    assert info["tyre_lift_off"] is False


def test_info_keys_are_checked_in_one_place():
    """``config.canonical_info_keys`` is the one check of an ``info_keys`` value (the config, the
    envs and the SB3 adapter call it); ``every_info_key`` the forms of every key, which the config
    stores as None; ``info_signals`` the kernel signals and the lift-off flag of the keys."""
    from qcar_env.config import every_info_key, info_signals

    assert canonical_info_keys("z_s") == ("z_s",) == qcar_env.EnvConfig(info_keys="z_s").info_keys
    assert canonical_info_keys(None) == canonical_info_keys("all") == canonical_info_keys(["all"]) == INFO_SIGNALS
    assert [every_info_key(k) for k in (None, "all", ["all"], ("all",), (), ["all", "t"], "t")] == [
        True, True, True, True, False, False, False]
    assert info_signals(["tyre_lift_off", "force", "z_s"]) == (("z_s", "force"), True)
    assert info_signals(()) == ((), False) and info_signals(None) == (K.SIGNALS, True)
    with pytest.raises(ValueError, match=r"info_keys names 't' twice: \['t', 'force', 't'\]"):
        canonical_info_keys(["t", "force", "t"])
    with pytest.raises(ValueError, match="unknown info key 'all'"):
        canonical_info_keys(["all", "t"])


def test_info_functions_match_the_signal_row():
    """The generated info functions give {key: signal value} (tyre_lift_off: contact force <= 0)
    in the canonical key order, for the full info, subsets and none."""
    row = np.random.default_rng(0).normal(size=K.N_SIG + K.N_OUT).tolist()
    all_keys = (*K.SIGNALS, "tyre_lift_off")
    for contact in (-1.0, 1.0):
        row[K.G_CONTACT] = contact
        for keys in (None, (), ("t",), ("tyre_lift_off",), ("force", "z_s", "tyre_lift_off"), all_keys[::-1]):
            order = all_keys if keys is None else canonical_info_keys(keys)
            want = {k: (row[K.G_CONTACT] <= 0.0 if k == "tyre_lift_off" else row[K.SIG[k]]) for k in order}
            got = info_builder(keys)(row)
            assert list(got.items()) == list(want.items())
            assert all(type(v) is type(want[k]) for k, v in got.items())
    assert pickle.loads(pickle.dumps(info_builder(None))) is info_builder(None)


def test_workspace_of_another_shape_is_refused():
    env = QuarterCarMREnv()
    env.reset(seed=0)
    b = env._batch
    step = K.single_stepper(b.variant, b.lean, b.uniform)  # the dispatcher (the env calls its entry point with its own arrays)
    with pytest.raises(ValueError, match="workspace"):
        step(b.F[:-1].copy(), 1.0)
    bad = b.F.copy()
    bad[K.F_C + K.C_NOBS] = K.K_MAX + 1  # more observations than its row holds
    with pytest.raises(ValueError, match="workspace"):
        step(bad, 1.0)
    with pytest.raises(TypeError):  # a strided view: the views are made from a contiguous array's address
        step(np.repeat(b.F, 2)[::2], 1.0)


def test_entry_point_is_the_dispatcher_s_function():
    """The env steps through the compiled entry point; the dispatcher gives the same workspace
    and observation bit for bit, and a pickled env makes its entry point again."""
    envs = [QuarterCarMREnv(), QuarterCarMREnv()]
    for env in envs:
        env.reset(seed=4)
    a, b = (env._batch for env in envs)
    assert a.step1 is not K.single_stepper(a.variant, a.lean, a.uniform)
    dispatcher = K.single_stepper(b.variant, b.lean, b.uniform)
    for v in np.linspace(0.0, 5.0, 40):
        a.step1(a.F, float(v))
        dispatcher(b.F, float(v))
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.obs, b.obs)
    clone = pickle.loads(pickle.dumps(envs[0]))
    assert clone._batch.step1 is a.step1
    # the observation row is a view of the workspace, also after unpickling
    assert np.shares_memory(a.obs, a.F) and np.shares_memory(clone._batch.obs, clone._batch.F)
    np.testing.assert_array_equal(clone._batch.obs, a.obs)
    np.testing.assert_array_equal(clone.step(np.array([2.0], np.float32))[0],
                                  envs[0].step(np.array([2.0], np.float32))[0])


def test_action_clipping_and_normalized_mapping():
    env = QuarterCarMREnv(road="flat", info_keys=["voltage"])
    env.reset(seed=0)
    *_, info = env.step(np.array([9.0], np.float32))
    assert info["voltage"] == 5.0
    *_, info = env.step(np.array([-3.0], np.float32))
    assert info["voltage"] == 0.0
    envn = QuarterCarMREnv(road="flat", normalized_action=True, info_keys=["voltage"])
    envn.reset(seed=0)
    *_, info = envn.step(np.array([0.0], np.float32))
    assert info["voltage"] == pytest.approx(2.5)
    *_, info = envn.step(np.array([-1.0], np.float32))
    assert info["voltage"] == 0.0


def test_reward_is_the_documented_formula():
    env = QuarterCarMREnv(road="paper_sine_2.1", control_dt=0.001, sim_dt=0.001,
                          reward={"w_z": 2.0, "z_ref": 0.01, "w_a": 0.5, "a_ref": 2.0}, info_keys=["z_s", "ddz_s"])
    env.reset(seed=0)
    for _ in range(300):
        _, reward, *_, info = env.step(np.array([1.0], np.float32))
    # one sub-step per control step: the average is the end-of-step value
    expected = -(2.0 * (info["z_s"] / 0.01) ** 2 + 0.5 * (info["ddz_s"] / 2.0) ** 2)
    assert reward == pytest.approx(expected, rel=1e-12)


def test_same_seed_bit_identical_and_different_seeds_differ():
    def run(seed: int) -> np.ndarray:
        env = gym.make("QuarterCarMR-v0", obs_noise={"ddz_s": 0.1})
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(200):
            obs, *_ = env.step(env.action_space.sample())
            out.append(obs)
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)


def test_sensor_noise_has_the_configured_std():
    env = QuarterCarMREnv(road="flat", obs_noise={"z_s": 0.01})
    env.reset(seed=0)
    z = np.array([env.step(np.array([0.0], np.float32))[0][0] for _ in range(4000)])
    assert np.std(z) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(z)) < 0.001


def test_pickle_round_trip_continues_identically():
    env = QuarterCarMREnv(road="iso_C")
    env.reset(seed=5)
    for _ in range(50):
        env.step(np.array([1.0], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(50):
        a = env.step(np.array([3.0], np.float32))
        b = clone.step(np.array([3.0], np.float32))
        assert a[0].tobytes() == b[0].tobytes() and a[1] == b[1]


@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy])
def test_copies_keep_the_workspace_views(clone):
    """The single env's batch arrays are views of one workspace: a copy must rebuild them, or
    its resets would write arrays that its steps do not read."""
    env = QuarterCarMREnv(info_keys=["z_s", "tyre_lift_off"])  # the info builder travels too
    env.reset(seed=3)
    env.step(np.array([2.0], np.float32))
    twin = clone(env)
    b = twin._batch
    for view in (b.W, b.C, b.sig, b.out, b.actions, b.obs):
        assert np.shares_memory(view, b.F)
    assert np.shares_memory(b.obs0, b.obs)
    # the step's fast path and the reader of its results: the copy's own workspace
    assert twin._fast[1] is b.F and twin._values.args[0].obj is b.F
    for e in (env, twin):
        e.reset(seed=11)
    for _ in range(30):
        a = env.step(np.array([4.0], np.float32))
        c = twin.step(np.array([4.0], np.float32))
        assert a[0].tobytes() == c[0].tobytes() and a[1:4] == c[1:4] and a[4] == c[4]
        assert set(c[4]) == {"z_s", "tyre_lift_off"}


def test_every_real_form_of_an_action_is_the_same_action():
    forms = [np.array([3.0], np.float32), np.array([3.0]), np.array([3.0], np.float16), np.array([3], np.int64),
             np.array([3], np.uint8), np.array([3.0], np.longdouble), np.array(3.0), np.float32(3.0), 3, 3.0,
             [3.0], np.array([3.0])[::-1]]
    results = []
    for a in forms:
        env = QuarterCarMREnv(road="paper_sine_2.1", info_keys=["voltage_cmd"])
        env.reset(seed=0)
        results.append([env.step(a)[:2] for _ in range(3)])
        assert env.step(a)[4]["voltage_cmd"] == 3.0
    for r in results[1:]:
        assert all(o.tobytes() == o0.tobytes() and x == x0 for (o, x), (o0, x0) in zip(r, results[0]))
    env = QuarterCarMREnv(road="flat", info_keys=["voltage_cmd"])
    env.reset(seed=0)
    assert env.step(np.array([True]))[4]["voltage_cmd"] == 1.0  # a bool array is 0 or 1 V


@pytest.mark.parametrize("action", [np.array([np.nan], np.float32), np.array([np.inf], np.float32),
                                    np.array([1.0, 2.0], np.float32), np.zeros((1, 1), np.float32),
                                    np.array(["x"]), np.array([1 + 2j]), np.array([1.0], object), {"v": 1.0}])
def test_bad_actions_raise_and_lose_nothing(action):
    env = QuarterCarMREnv(road="paper_sine_2.1")
    env.reset(seed=0)
    obs1, *_ = env.step(np.array([1.0], np.float32))
    with pytest.raises(ValueError):
        env.step(action)
    ref = QuarterCarMREnv(road="paper_sine_2.1")
    ref.reset(seed=0)
    ref.step(np.array([1.0], np.float32))
    assert env.step(np.array([1.0], np.float32))[0].tobytes() == ref.step(np.array([1.0], np.float32))[0].tobytes()


@pytest.mark.parametrize("kwargs, needle", [
    ({"vehicle": "truck"}, "eshkabilov"),
    ({"damper": "magic"}, "bouc_wen"),
    ({"damper_input": "absolute"}, "relative"),
    ({"observation": ["z_s", "nope"]}, "dz_s"),
    ({"reward": {"w_q": 1.0}}, "w_z"),
    ({"road": "paper_sine_3"}, "paper_sine_2.1"),
    ({"speed": 3}, "vehicle"),
    ({"vehicle": {"preset": "passenger", "mass": 3}}, "m_s"),
    ({"damper": {"model": "dahl", "rho2": 1}}, "rho"),
    ({"control_dt": 0.0105}, "multiple"),
])
def test_unknown_names_raise_listing_valid_ones(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        QuarterCarMREnv(**kwargs)


def test_unknown_reset_option_raises():
    env = QuarterCarMREnv()
    with pytest.raises(ValueError, match="road"):
        env.reset(seed=0, options={"rod": "bump"})


def test_numerical_blow_up_terminates_with_error_and_finite_obs():
    # an explicit RK4 step of 0.1 s is unstable for the 6.8 Hz wheel mode (|λ h| = 4.3 > 2.8)
    kw = dict(road="paper_sine_2.1", control_dt=0.1, sim_dt=0.1, episode_seconds=1e4)
    # lean: the outputs-only path (no info keys)
    env, lean = QuarterCarMREnv(info_keys="all", **kw), QuarterCarMREnv(info_keys=(), **kw)
    env.reset(seed=0)
    lean.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0], np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        obs2, reward2, terminated2, truncated2, info2 = lean.step(np.array([0.0], np.float32))
        assert obs2.tobytes() == obs.tobytes() and (reward2, terminated2, truncated2) == (reward, terminated, truncated)
        if terminated:
            break
    assert terminated and not truncated
    assert "non-finite" in info["error"]
    assert info2 == {"error": info["error"]} and f"t = {info['t']:.4f} s" in info["error"]


def test_render_rgb_array():
    env = gym.make("QuarterCarMR-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()
    env.close()


def test_config_yaml_matches_defaults(tmp_path):
    from qcar_env.config import EnvConfig

    assert EnvConfig.from_dict({"config": "default"}) == EnvConfig()
    path = tmp_path / "c.yaml"
    path.write_text("damper: dahl\nv_max: 4.0\nbogus: 1\n")
    with pytest.raises(ValueError, match="bogus"):
        EnvConfig.from_dict({"config": str(path)})
    path.write_text("damper: dahl\nv_max: 4.0\n")
    env = QuarterCarMREnv(config=str(path))
    assert env.config.damper.name == "dahl" and env.action_space.high[0] == 4.0


def test_import_registers():
    assert "QuarterCarMR-v0" in gym.registry and qcar_env.__version__


def test_sync_vector_env_merges_infos_of_different_road_kinds():
    # gymnasium merges per-env info dicts key by key: a road spec must not hold None where
    # another env's holds a mapping (an obstacle's absent ``base`` is left out instead)
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=4, vectorization_mode="sync")
    kinds = set()
    for seed in range(12):
        _, info = venv.reset(seed=seed)
        kinds |= set(info["road_spec"]["kind"].tolist())  # merged: a dict of per-env arrays
        obs, *_ = venv.step(np.ones((4, 1), np.float32))
        assert np.isfinite(obs).all()
    assert len(kinds) >= 3
    venv.close()
