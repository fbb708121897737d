"""SB3VecEnv: the native vector env as a Stable-Baselines3 VecEnv (DummyVecEnv semantics)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

import qcar_env  # noqa: F401  (registers QuarterCarMR-v0)
from qcar_env import kernel as K
from qcar_env.config import DEFAULT_INFO_KEYS
from qcar_env.sb3 import SB3VecEnv, make_sb3_vec_env
from qcar_env.vector_env import QuarterCarMRVectorEnv

# MIXED's diverging episodes give rewards beyond float32 (SB3 stores float32): as in DummyVecEnv
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")

SHORT = {"episode_seconds": 0.2, "normalized_action": True}
NOISY = {**SHORT, "obs_noise": {"z_s": 1e-3}, "randomize": {"vehicle": {"m_s": {"uniform": [0.8, 1.2]}}}}
# most episodes diverge (terminate) after a few steps, at different times; the others truncate
MIXED = {**SHORT, "sim_dt": 0.01, "vehicle": {"m_u": 1.0}, "randomize": {"vehicle": {"m_u": {"uniform": [1.0, 80.0]}}}}


def _actions(steps: int, n: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, n, 1)).astype(np.float32)


def _assert_same_info(a: dict, b: dict) -> None:
    assert set(a) == set(b), sorted(set(a) ^ set(b))
    for key, value in b.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(a[key], value) and a[key].dtype == value.dtype, key
        else:
            assert a[key] == value and type(a[key]) is type(value), key


# ----------------------------------------------------------------------------- SB3 semantics


@pytest.mark.parametrize("cfg", [{**NOISY, "info_keys": "all"}, MIXED,
                                 {**MIXED, "info_keys": ("ddz_s", "tyre_lift_off", "z_s")}],
                         ids=["noisy-all_info", "mixed", "mixed-info_keys"])
def test_matches_dummy_vec_env_of_single_envs(cfg: dict) -> None:
    n = 4
    ours = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=n, **cfg))
    ref = DummyVecEnv([lambda: gym.make("QuarterCarMR-v0", **cfg) for _ in range(n)])
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    ours.seed(30)
    ref.seed(30)
    o1, o2 = ours.reset(), ref.reset()
    assert o1.dtype == o2.dtype and np.array_equal(o1, o2)
    for i in range(n):
        _assert_same_info(ours.reset_infos[i], ref.reset_infos[i])
    dones_seen = 0
    for a in _actions(45, n):
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert np.array_equal(o1, o2) and o1.dtype == o2.dtype
        assert np.array_equal(r1, r2) and r1.dtype == r2.dtype
        assert np.array_equal(d1, d2) and d1.dtype == d2.dtype
        for i in range(n):
            _assert_same_info(i1[i], i2[i])
            if d1[i]:
                _assert_same_info(ours.reset_infos[i], ref.reset_infos[i])
        dones_seen += int(d1.sum())
    assert dones_seen >= n


def test_truncation_sets_terminal_observation_and_time_limit() -> None:
    n = 3
    cfg = {**SHORT, "info_keys": ["t"]}
    venv = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=n, **cfg))
    ref = QuarterCarMRVectorEnv(num_envs=n, **cfg)  # NEXT_STEP
    venv.seed(1)
    venv.reset()
    ref.reset(seed=1)
    actions = _actions(20, n)
    for k, a in enumerate(actions):
        obs, rew, dones, infos = venv.step(a)
        robs, rrew, te, tr, rinfo = ref.step(a)
        assert np.array_equal(rew, rrew.astype(np.float32))
        if k < 19:
            assert not dones.any() and np.array_equal(obs, robs)
            assert all(info["TimeLimit.truncated"] is False for info in infos)
            assert all("terminal_observation" not in info for info in infos)
    assert dones.all() and tr.all() and not te.any()
    for i in range(n):
        assert infos[i]["TimeLimit.truncated"] is True
        assert np.array_equal(infos[i]["terminal_observation"], robs[i])
        assert infos[i]["t"] == pytest.approx(0.2)
        assert venv.reset_infos[i]["t"] == 0.0 and "road_spec" in venv.reset_infos[i]
    robs, *_ = ref.step(actions[0])  # NEXT_STEP returns the reset observation one step later
    assert np.array_equal(obs, robs)


def test_termination_is_not_a_time_limit() -> None:
    venv = make_sb3_vec_env(6, **MIXED)
    venv.seed(0)
    venv.reset()
    terminated = 0
    for a in _actions(30, 6):
        _, _, dones, infos = venv.step(a)
        for d, info in zip(dones, infos):
            if d and "error" in info:
                terminated += 1
                assert info["TimeLimit.truncated"] is False and "terminal_observation" in info
            elif d:
                assert info["TimeLimit.truncated"] is True
    assert terminated > 0


def test_seed_then_reset_is_reproducible() -> None:
    venv = make_sb3_vec_env(4, **NOISY, info_keys=["e_mr"])
    actions = _actions(30, 4)

    def run():
        out = [venv.reset()]
        for a in actions:
            obs, rew, dones, infos = venv.step(a)
            out += [obs, rew, dones, np.array([info["e_mr"] for info in infos])]
        return out

    venv.seed(17)
    a = run()
    venv.seed(17)
    b = run()
    c = run()  # unseeded: continues the generators
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])
    # env i equals the single env seeded 17 + i
    single = gym.make("QuarterCarMR-v0", **NOISY)
    obs, _ = single.reset(seed=17 + 2)
    assert np.array_equal(a[0][2], obs)


def test_returned_arrays_are_fresh() -> None:
    venv = make_sb3_vec_env(2, **SHORT)
    venv.seed(0)
    obs0 = venv.reset()
    kept = obs0.copy()
    o1, r1, d1, _ = venv.step(np.zeros((2, 1), np.float32))
    keep1 = (o1.copy(), r1.copy(), d1.copy())
    for _ in range(25):
        venv.step(np.ones((2, 1), np.float32))
    assert np.array_equal(obs0, kept)
    assert all(np.array_equal(x, y) for x, y in zip((o1, r1, d1), keep1))


def test_options_attributes_and_helpers() -> None:
    base = gym.make_vec("QuarterCarMR-v0", num_envs=3, **SHORT)
    assert base.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    venv = SB3VecEnv(base)
    assert isinstance(venv, VecEnv)
    assert base.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP  # switched by the adapter
    venv.set_options({"road": "paper_step"})
    venv.reset()
    assert all(info["road_spec"]["kind"] == "step" for info in venv.reset_infos)
    venv.set_options([{"road": "flat"}, {}, {"road": "paper_sine_2.1"}])
    venv.reset()
    assert venv.reset_infos[0]["road_spec"]["kind"] != venv.reset_infos[2]["road_spec"]["kind"]
    venv.set_options({"speed": 1})
    with pytest.raises(ValueError, match="unknown reset option"):
        venv.reset()
    venv.set_options(None)

    assert venv.get_attr("render_mode") == [None] * 3
    assert venv.get_attr("max_episode_steps", indices=[0, 2]) == [20, 20]
    gens = venv.get_attr("np_random")
    assert len({id(g) for g in gens}) == 3
    venv.set_attr("custom_flag", 7)
    assert venv.get_attr("custom_flag", indices=1) == [7]
    with pytest.raises(ValueError, match="shared"):
        venv.set_attr("custom_flag", 8, indices=[0])
    assert venv.env_method("__repr__", indices=[0, 1]) == [repr(base)] * 2
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3
    assert venv.has_attr("config") and not venv.has_attr("no_such_thing")

    helper = make_sb3_vec_env(2, info_keys=("z_s", "tyre_lift_off"))
    assert helper.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    helper.reset()
    _, _, _, infos = helper.step(np.zeros((2, 1), np.float32))
    assert set(infos[0]) == {"z_s", "tyre_lift_off", "TimeLimit.truncated"}
    assert set(helper.reset_infos[0]) == {"z_s", "tyre_lift_off", "road_spec"}  # the env's info_keys
    # the adapter's own info_keys select the step infos only
    own = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2), info_keys=("t",))
    own.reset()
    _, _, _, infos = own.step(np.zeros((2, 1), np.float32))
    assert set(infos[1]) == {"t", "TimeLimit.truncated"}
    assert set(own.reset_infos[1]) == {*DEFAULT_INFO_KEYS, "road_spec"}
    # an energy integral among the adapter's keys: the kernel's full loop, the values of an env
    # made to report it
    own = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2), info_keys=("e_mr",))
    ref = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2, info_keys=["e_mr"]))
    assert not own.venv.batch.lean and not ref.venv.batch.lean
    full = K.stepper(own.venv.batch.variant, lean=False, uniform=True)
    assert own.venv._kernel is full and own.venv.batch._kernel is full  # the env's and its batch's
    for v in (own, ref):
        v.seed(5)
        v.reset()
    for a in _actions(12, 2):
        (o1, r1, _, i1), (o2, r2, _, i2) = own.step(a * 5.0), ref.step(a * 5.0)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and i1 == i2 and i1[0]["e_mr"] != 0.0
    with pytest.raises(ValueError, match="unknown info key"):
        make_sb3_vec_env(1, info_keys=("zz",))
    with pytest.raises(TypeError):
        SB3VecEnv(gym.make("QuarterCarMR-v0"))
    with pytest.raises(ValueError, match="wrappers"):
        SB3VecEnv(gym.wrappers.vector.RecordEpisodeStatistics(gym.make_vec("QuarterCarMR-v0", num_envs=2)))


def test_info_keys_take_the_env_argument_forms() -> None:
    """The adapter's ``info_keys`` goes through the env's one check (``config.canonical_info_keys``):
    a single name, ``"all"`` or ``["all"]``, and the same errors."""
    from qcar_env.config import INFO_SIGNALS

    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, info_keys="all")
    assert SB3VecEnv(venv, info_keys="t")._info_keys == ("t",)
    assert SB3VecEnv(venv, info_keys=["all"])._info_keys == SB3VecEnv(venv, info_keys="all")._info_keys == INFO_SIGNALS
    with pytest.raises(ValueError, match="info_keys names 't' twice"):
        SB3VecEnv(venv, info_keys=["t", "force", "t"])
    with pytest.raises(ValueError, match="list of names"):
        SB3VecEnv(venv, info_keys=5)


def test_pickled_adapter_continues_identically() -> None:
    """A pickled adapter (with a subset of info keys, whose functions are made again) steps on
    exactly as the original, through autoresets and their reset infos."""
    venvs = [SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=3, max_episode_steps=7,
                                    info_keys=["z_s", "tyre_lift_off"]))]
    venvs[0].seed(2)
    venvs[0].reset()
    actions = np.random.default_rng(0).uniform(0.0, 5.0, (20, 3, 1)).astype(np.float32)
    for a in actions[:4]:
        venvs[0].step(a)
    venvs.append(pickle.loads(pickle.dumps(venvs[0])))
    n_done = 0
    for a in actions[4:]:
        (o1, r1, d1, i1), (o2, r2, d2, i2) = (v.step(a) for v in venvs)
        n_done += int(d1.sum())
        assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes() and np.array_equal(d1, d2)
        assert [set(i) for i in i1] == [set(i) for i in i2]
        for x, y in zip(i1, i2):
            assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)
        assert venvs[0].reset_infos == venvs[1].reset_infos
    assert n_done == 6  # every env's time limit at steps 7 and 14
    assert set(venvs[1].reset_infos[0]) >= {"z_s", "tyre_lift_off", "road_spec"}


def test_render_env_zero() -> None:
    venv = make_sb3_vec_env(2, render_mode="rgb_array", **SHORT)
    venv.reset()
    img = venv.render()
    assert img.dtype == np.uint8 and img.ndim == 3
    venv.close()


# ----------------------------------------------------------------------------- SB3 algorithms


def test_ppo_learns_on_the_adapter() -> None:
    venv = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=4, normalized_action=True))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 1)


def test_ppo_with_vec_normalize_and_vec_monitor() -> None:
    venv = VecNormalize(VecMonitor(make_sb3_vec_env(4, **SHORT)), gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    assert len(model.ep_info_buffer) >= 4 and all(ep["l"] == 20 for ep in model.ep_info_buffer)
    assert venv.obs_rms.count > 256
