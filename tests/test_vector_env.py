"""QuarterCarMRVectorEnv: equivalence with the single env (as gymnasium's
test_cartpole_vector_equiv), autoreset modes, seeding, spaces, bad input."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import qcar_env  # noqa: F401  (registers QuarterCarMR-v0)
from qcar_env import kernel as K
from qcar_env.config import DEFAULT_INFO_KEYS
from qcar_env.env import QuarterCarMREnv
from qcar_env.vector_env import INFO_SIGNALS, QuarterCarMRVectorEnv

SHORT = {"episode_seconds": 0.2, "info_keys": "all"}  # 20 control steps per episode, every info key
NOISY = {"episode_seconds": 0.2, "normalized_action": True, "obs_noise": {"z_s": 1e-3, "ddz_s": 0.05},
         "randomize": {"vehicle": {"m_s": {"uniform": [0.8, 1.2]}}}, "info_keys": "all"}
# a stiff wheel at sim_dt = control_dt: most episodes diverge (terminate) after a few steps, at
# different times per env; the others are truncated after 20 steps
MIXED = {"episode_seconds": 0.2, "sim_dt": 0.01, "vehicle": {"m_u": 1.0},
         "randomize": {"vehicle": {"m_u": {"uniform": [1.0, 80.0]}}}, "info_keys": "all"}
# the same with a few info keys, without t (terminations included: ``error``, whose message
# gives the time, is always reported)
LEAN = {**MIXED, "info_keys": ["z_s", "ddz_s", "tyre_lift_off"]}
# the default info (no energy integrals) and with it the kernel's lean loop, on the default road mixture
DEFAULT = {"episode_seconds": 0.2}
CONFIGS = {"short": SHORT, "noisy": NOISY, "mixed": MIXED, "lean": LEAN, "default": DEFAULT}


def _actions(cfg: dict, steps: int, n: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if cfg.get("normalized_action"):
        return rng.uniform(-1.3, 1.3, (steps, n, 1)).astype(np.float32)
    return rng.uniform(-0.5, 5.5, (steps, n, 1)).astype(np.float32)  # includes out-of-range values


def _single_run(env: gym.Env, seed: int, actions: np.ndarray, same_step: bool = False):
    """Drive a single env as a NEXT_STEP (or SAME_STEP) vector env drives each of its envs."""
    obs, info = env.reset(seed=seed)
    first = (obs, info)
    steps = []
    done = False
    for a in actions:
        if done and not same_step:
            obs, info = env.reset()
            steps.append((obs, 0.0, False, False, info, None))
            done = False
            continue
        obs, r, te, tr, info = env.step(a)
        done = te or tr
        final = None
        if done and same_step:
            final = (obs, info)
            obs, info = env.reset()
            done = False
        steps.append((obs, r, te, tr, info, final))
    return first, steps


def _assert_info_row(vinfo: dict, i: int, sinfo: dict) -> None:
    """Env i's part of a vector info equals the single env's info: same keys, same values."""
    present = {k for k in vinfo if not k.startswith("_") and k not in ("final_obs", "final_info")
               and vinfo["_" + k][i]}
    assert present == set(sinfo), (sorted(present ^ set(sinfo)))
    for key, value in sinfo.items():
        got = vinfo[key][i]
        if isinstance(value, float):
            assert type(got) is np.float64 and (got == value or (np.isnan(got) and np.isnan(value))), key
        elif isinstance(value, bool):
            assert type(got) is np.bool_ and bool(got) == value, key
        else:
            assert got == value, key


def _assert_row_matches(vec_steps, i: int, first, steps) -> None:
    (vobs, vinfo), vsteps = vec_steps
    assert np.array_equal(vobs[i], first[0])
    _assert_info_row(vinfo, i, first[1])
    for k, ((obs, r, te, tr, info), (sobs, sr, ste, str_, sinfo, _)) in enumerate(zip(vsteps, steps)):
        assert obs.dtype == np.float32 and np.array_equal(obs[i], sobs), k
        assert r[i] == sr, k
        assert bool(te[i]) == ste and bool(tr[i]) == str_, k
        _assert_info_row(info, i, sinfo)


def _vec_run(venv: gym.vector.VectorEnv, seed, actions: np.ndarray):
    first = venv.reset(seed=seed)
    return first, [venv.step(a) for a in actions]


# ----------------------------------------------------------------------------- construction


def test_make_vec_returns_native_vector_env() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = gym.make_vec("QuarterCarMR-v0", num_envs=4)
    assert type(venv) is QuarterCarMRVectorEnv
    assert venv.num_envs == 4
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert venv.metadata["render_fps"] == 100 and venv.metadata["render_modes"] == ["rgb_array"]
    assert venv.max_episode_steps == 1000  # episode_seconds / control_dt (no registered limit: no wrapper)
    assert venv.spec is not None and venv.spec.id == "QuarterCarMR-v0"
    # the default info (config.DEFAULT_INFO_KEYS, no energy integral), and with it the kernel's lean loop
    keys = {*DEFAULT_INFO_KEYS, *("_" + k for k in DEFAULT_INFO_KEYS)}
    obs, info = venv.reset(seed=1)
    assert set(info) == {*keys, "road_spec", "_road_spec"} and venv.batch.lean
    assert set(venv.step(np.full((4, 1), 2.0, np.float32))[4]) == keys
    venv.close()
    venv.close()


@pytest.mark.parametrize("cfg", [SHORT, NOISY], ids=["volts", "normalized"])
def test_spaces_match_single_env(cfg: dict) -> None:
    n = 3
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=n, **cfg)
    single = QuarterCarMREnv(**cfg)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, n)
    assert venv.action_space == batch_space(single.action_space, n)
    assert venv.observation_space.dtype == np.float32 and venv.action_space.shape == (n, 1)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (n, 8) and obs.dtype == np.float32 and venv.observation_space.contains(obs)
    obs, rew, te, tr, info = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)
    assert rew.dtype == np.float64 and rew.shape == (n,)
    assert te.dtype == np.bool_ and tr.dtype == np.bool_ and te.shape == tr.shape == (n,)
    for key in INFO_SIGNALS:
        assert info[key].shape == (n,) and info["_" + key].all()
    assert info["tyre_lift_off"].dtype == np.bool_ and info["z_s"].dtype == np.float64


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        QuarterCarMRVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="max_episode_steps"):
        QuarterCarMRVectorEnv(max_episode_steps=0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        QuarterCarMRVectorEnv(autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="unknown env argument"):
        QuarterCarMRVectorEnv(wheel_count=4)
    with pytest.raises(ValueError, match="render_mode"):
        QuarterCarMRVectorEnv(render_mode="human")
    venv = QuarterCarMRVectorEnv(num_envs=2)
    with pytest.raises(ValueError, match="length"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="unknown reset option"):
        venv.reset(options={"speed": 3})


# ----------------------------------------------------------------------------- equivalence


@pytest.mark.parametrize("name", list(CONFIGS))
def test_one_env_equals_gym_make(name: str) -> None:
    cfg = CONFIGS[name]
    actions = _actions(cfg, 70, 1)
    single = gym.make("QuarterCarMR-v0", **cfg)
    first, steps = _single_run(single, 42, actions[:, 0])
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=1, **cfg)
    vec = _vec_run(venv, 42, actions)
    _assert_row_matches(vec, 0, first, steps)
    resets = sum(1 for s in steps if "road_spec" in s[4])
    assert resets >= 3  # several episodes, autoresets included


@pytest.mark.parametrize("damper", ["passive", "bingham", "dahl", "lugre", "spencer", {"model": "bouc_wen", "n": 1.5}],
                         ids=["passive", "bingham", "dahl", "lugre", "spencer", "bouc_wen_n1.5"])
def test_one_env_equals_single_env_for_every_damper(damper) -> None:
    # the single env's stepper (the batch's blocks on its workspace) against the batch kernel, per model
    cfg = {**SHORT, "damper": damper, "road": "paper_sine_noise"}
    actions = _actions(cfg, 25, 1)
    first, steps = _single_run(QuarterCarMREnv(**cfg), 8, actions[:, 0])
    _assert_row_matches(_vec_run(QuarterCarMRVectorEnv(num_envs=1, **cfg), 8, actions), 0, first, steps)


def test_one_env_equals_raw_env_with_tight_time_limit() -> None:
    # max_episode_steps below episode_seconds: gym.make's TimeLimit truncates, as the kernel does
    actions = _actions(SHORT, 60, 1)
    single = gym.make("QuarterCarMR-v0", max_episode_steps=13, **SHORT)
    first, steps = _single_run(single, 5, actions[:, 0])
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=1, max_episode_steps=13, **SHORT)
    _assert_row_matches(_vec_run(venv, 5, actions), 0, first, steps)
    assert sum(s[3] for s in steps) == 4

    raw = QuarterCarMREnv(**NOISY)
    first, steps = _single_run(raw, 9, _actions(NOISY, 50, 1)[:, 0])
    venv = QuarterCarMRVectorEnv(num_envs=1, **NOISY)
    _assert_row_matches(_vec_run(venv, 9, _actions(NOISY, 50, 1)), 0, first, steps)


@pytest.mark.parametrize("name", ["noisy", "mixed", "lean"])
def test_env_i_equals_single_env_seeded_s_plus_i(name: str) -> None:
    cfg = CONFIGS[name]
    n = 4
    actions = _actions(cfg, 60, n)
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=n, **cfg)
    vec = _vec_run(venv, 100, actions)
    for i in range(n):
        first, steps = _single_run(gym.make("QuarterCarMR-v0", **cfg), 100 + i, actions[:, i])
        _assert_row_matches(vec, i, first, steps)
        for _, _, te, _, info, _ in steps:
            assert ("error" in info) == te and (not te or " t = " in info["error"])
    if name in ("mixed", "lean"):
        te = np.array([s[2] for s in vec[1]])
        tr = np.array([s[3] for s in vec[1]])
        assert te.any() and tr.any()
        assert len({tuple(np.flatnonzero(t)) for t in te if t.any()}) > 1  # not all at once
        for _, _, te, _, info in vec[1]:
            assert ("error" in info) == te.any()
            if te.any():
                assert np.array_equal(info["_error"], te)
                assert all(isinstance(info["error"][j], str) for j in np.flatnonzero(te))


def test_envs_across_kernel_blocks_follow_the_single_env() -> None:
    """The kernel steps envs in blocks of K.BLOCK (SIMD across a block): envs at both ends of
    the first block, in the second block and in the partial last one each equal their single
    env, over mixture roads with autoresets."""
    cfg = {"episode_seconds": 0.15}
    n = K.BLOCK + 3
    actions = _actions(cfg, 40, n)
    vec = _vec_run(gym.make_vec("QuarterCarMR-v0", num_envs=n, **cfg), 21, actions)
    for i in (0, K.BLOCK - 1, K.BLOCK, n - 1):
        first, steps = _single_run(gym.make("QuarterCarMR-v0", **cfg), 21 + i, actions[:, i])
        _assert_row_matches(vec, i, first, steps)


def test_seed_list_and_unseeded_resets_follow_the_single_env() -> None:
    n = 3
    seeds = [11, None, 3]
    actions = _actions(NOISY, 25, n)
    venv = QuarterCarMRVectorEnv(num_envs=n, **NOISY)
    phase1 = _vec_run(venv, seeds, actions)
    assert venv.np_random_seed[0] == 11 and venv.np_random_seed[2] == 3
    phase2 = _vec_run(venv, None, actions)  # reset() without a seed continues each generator
    for i in (0, 2):
        single = gym.make("QuarterCarMR-v0", **NOISY)
        first, steps = _single_run(single, seeds[i], actions[:, i])
        _assert_row_matches(phase1, i, first, steps)
        first, steps = _single_run(single, None, actions[:, i])
        _assert_row_matches(phase2, i, first, steps)


_EPISODE_KEYS = ("road_spec", "vehicle", "damper")  # dicts: one per env here, split per key by SyncVectorEnv


def _assert_same_vector_info(ours: dict, sync: dict) -> None:
    assert set(ours) == set(sync), sorted(set(ours) ^ set(sync))
    for key, value in sync.items():
        if key in _EPISODE_KEYS:
            mask = sync["_" + key]
            assert np.array_equal(ours["_" + key], mask)
            assert all(isinstance(ours[key][i], dict) for i in np.flatnonzero(mask))
        elif key == "final_info":
            _assert_same_vector_info(ours[key], value)
        elif key == "final_obs":
            for a, b in zip(ours[key], value, strict=True):
                assert (a is None and b is None) or (np.array_equal(a, b) and a.dtype == b.dtype)
        elif not key.startswith("_") or key[1:] not in _EPISODE_KEYS:
            assert ours[key].dtype == value.dtype and np.array_equal(ours[key], value), key


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_matches_sync_vector_env(mode: AutoresetMode) -> None:
    # the same info structure (keys, masks, dtypes, values) as SyncVectorEnv over single envs
    # (one road kind: SyncVectorEnv's _add_info fails on road_spec dicts of different shapes, e.g.
    # a bump with ``base: None`` next to one with a ``base`` dict)
    n = 4
    cfg = {**MIXED, "road": "iso_C"}
    actions = _actions(cfg, 45, n)
    ours = gym.make_vec("QuarterCarMR-v0", num_envs=n, autoreset_mode=mode, **cfg)
    sync = gym.make_vec("QuarterCarMR-v0", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **cfg)
    (o1, i1), (o2, i2) = ours.reset(seed=50), sync.reset(seed=50)
    assert np.array_equal(o1, o2)
    _assert_same_vector_info(i1, i2)
    for a in actions:
        r1, r2 = ours.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        _assert_same_vector_info(r1[4], r2[4])


# ----------------------------------------------------------------------------- autoreset modes


def test_same_step_final_obs_equals_next_step_terminal_obs() -> None:
    cfg = MIXED
    n = 1
    actions = _actions(cfg, 80, n)
    nxt = QuarterCarMRVectorEnv(num_envs=n, **cfg)
    same = QuarterCarMRVectorEnv(num_envs=n, autoreset_mode=AutoresetMode.SAME_STEP, **cfg)
    assert same.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    nxt.reset(seed=3)
    same.reset(seed=3)
    finals = 0
    for a in actions:
        o, r, te, tr, info = nxt.step(a)
        so, sr, ste, str_, sinfo = same.step(a)
        assert r[0] == sr[0] and te[0] == ste[0] and tr[0] == str_[0]
        if te[0] or tr[0]:
            finals += 1
            assert sinfo["_final_obs"][0] and np.array_equal(sinfo["final_obs"][0], o[0])
            assert sinfo["_final_info"][0]
            for key in INFO_SIGNALS:
                assert sinfo["final_info"][key][0] == info[key][0] and sinfo["final_info"]["_" + key][0]
            assert ("error" in sinfo["final_info"]) == bool(te[0]) and ("error" in info) == bool(te[0])
            if te[0]:
                assert sinfo["final_info"]["error"][0] == info["error"][0]
            assert "error" not in sinfo
            # the NEXT_STEP env returns the reset observation on its next step
            o, r, te, tr, info = nxt.step(a)
            assert np.array_equal(o, so) and r[0] == 0.0
            for key in (*INFO_SIGNALS, "road_spec"):
                assert info[key][0] == sinfo[key][0], key
        else:
            assert np.array_equal(o, so) and "final_obs" not in sinfo
    assert finals >= 3


@pytest.mark.parametrize("name", ["mixed", "lean"])
def test_same_step_rows_equal_single_env(name: str) -> None:
    cfg = CONFIGS[name]
    n = 4
    actions = _actions(cfg, 40, n)
    venv = QuarterCarMRVectorEnv(num_envs=n, autoreset_mode="SameStep", **cfg)
    venv.reset(seed=20)
    results = [venv.step(a) for a in actions]
    for i in range(n):
        _, steps = _single_run(QuarterCarMREnv(**cfg), 20 + i, actions[:, i], same_step=True)
        for (obs, r, te, tr, info), (sobs, sr, ste, str_, sinfo, final) in zip(results, steps):
            assert np.array_equal(obs[i], sobs) and r[i] == sr and te[i] == ste and tr[i] == str_
            _assert_info_row(info, i, sinfo)
            if final is None:
                assert "final_obs" not in info or not info["_final_obs"][i]
            else:
                assert info["_final_obs"][i] and np.array_equal(info["final_obs"][i], final[0])
                _assert_info_row(info["final_info"], i, final[1])


def test_disabled_mode_and_reset_mask() -> None:
    n = 3
    venv = QuarterCarMRVectorEnv(num_envs=n, autoreset_mode=AutoresetMode.DISABLED, **SHORT)
    obs0, _ = venv.reset(seed=0)
    a = np.full((n, 1), 1.0, np.float32)
    for _ in range(19):
        _, _, te, tr, _ = venv.step(a)
    _, _, te, tr, _ = venv.step(a)
    assert tr.all() and not te.any()
    with pytest.raises(RuntimeError, match="DISABLED"):
        venv.step(a)
    mask = np.array([True, False, True])
    obs, info = venv.reset(options={"reset_mask": mask})
    assert np.array_equal(info["_road_spec"], mask) and np.array_equal(info["_t"], mask)
    assert info["t"][0] == 0.0
    with pytest.raises(RuntimeError, match=r"\[1\]"):
        venv.step(a)
    venv.reset(options={"reset_mask": np.array([False, True, False])})
    _, _, te, tr, info = venv.step(a)
    assert not (te | tr).any() and np.allclose(info["t"], 0.01)


# ----------------------------------------------------------------------------- seeding, copies, options


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_compiled_autoreset_draws_equal_the_python_loop(mode: AutoresetMode) -> None:
    """The autoresets' compiled draws (``MixtureProgram``, for a config that draws its roads from
    the mixture and randomises nothing) give the per-env Python loop's observations, rewards,
    flags, reset infos and final infos, and leave the same batch arrays and generator states,
    over many autoresets; on the default mixture and on one with edge cases."""
    from test_kernel import MIXTURE_EDGES

    def run(compiled: bool, **kwargs):
        env = QuarterCarMRVectorEnv(num_envs=150, episode_seconds=0.05, autoreset_mode=mode, **kwargs)
        assert env._program is not None
        if not compiled:
            env._program = None
        env.reset(seed=3)
        acts = np.random.default_rng(0).uniform(0, 5, (33, 150, 1))
        steps = [env.step(a) for a in acts]
        return steps, env.batch.W.copy(), env._rng_state.copy()

    for kwargs in ({}, {"road_mixture": MIXTURE_EDGES}):
        (a, wa, sa), (b, wb, sb) = run(True, **kwargs), run(False, **kwargs)
        n_infos = 0
        for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(a, b):
            for x, y in ((o1, o2), (r1, r2), (te1, te2), (tr1, tr2)):
                np.testing.assert_array_equal(x, y)
            assert repr(i1) == repr(i2)
            n_infos += "road_spec" in i1
        assert n_infos >= 5  # an autoreset every six steps
        np.testing.assert_array_equal(wa, wb)
        np.testing.assert_array_equal(sa, sb)
    randomised = QuarterCarMRVectorEnv(num_envs=2, randomize={"vehicle": {"m_s": {"uniform": [0.9, 1.1]}}})
    assert randomised._program is None and QuarterCarMRVectorEnv(num_envs=2, road="iso_C")._program is None


def test_seeded_runs_are_bit_identical() -> None:
    n = 6
    actions = _actions(NOISY, 45, n)

    def run(seed):
        venv = gym.make_vec("QuarterCarMR-v0", num_envs=n, **NOISY)
        return _vec_run(venv, seed, actions)

    a, b, c = run(123), run(123), run(124)

    def flat(res):
        (obs, info), steps = res
        yield obs
        yield from (v for k, v in sorted(info.items()) if k != "road_spec" and k != "vehicle")
        for o, r, te, tr, inf in steps:
            yield from (o, r, te, tr)
            yield from (np.asarray(v) for k, v in sorted(inf.items()) if v.dtype != object)

    for x, y in zip(flat(a), flat(b), strict=True):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert not np.array_equal(a[0][0], c[0][0])
    assert list(a[0][1]["road_spec"]) == list(b[0][1]["road_spec"])


def test_returned_arrays_are_fresh_and_options() -> None:
    n = 2
    venv = QuarterCarMRVectorEnv(num_envs=n, **SHORT)
    obs0, info0 = venv.reset(seed=1, options={"road": "paper_sine_2.1"})
    assert all(spec["kind"] == "sine" for spec in info0["road_spec"])
    kept = obs0.copy()
    obs1, r1, te1, tr1, info1 = venv.step(np.ones((n, 1)))
    r_kept, z_kept = r1.copy(), info1["z_s"].copy()
    obs2, r2, *_ = venv.step(np.ones(n))  # (N,) accepted for the scalar action
    assert np.array_equal(obs0, kept) and np.array_equal(r1, r_kept) and np.array_equal(info1["z_s"], z_kept)
    assert obs2 is not obs1 and not np.shares_memory(obs2, obs1) and not np.shares_memory(r2, r1)
    # the kernel writes the next step (and a masked reset) into new arrays: what was returned stays
    kept2, r2_kept = obs2.copy(), r2.copy()
    venv.reset(options={"reset_mask": np.array([True, False])})
    venv.step(np.ones(n))
    assert np.array_equal(obs2, kept2) and np.array_equal(r2, r2_kept)
    # one road per env, then the mixture again for the next episode
    _, info = venv.reset(seed=1, options={"road": ["paper_step", None]})
    assert info["road_spec"][0]["kind"] == "step"
    single = QuarterCarMREnv(**SHORT)
    _, sinfo = single.reset(seed=2)
    assert info["road_spec"][1] == sinfo["road_spec"]


def test_bad_actions_raise() -> None:
    n = 4
    venv = QuarterCarMRVectorEnv(num_envs=n, info_keys=["voltage_cmd"])
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((n, 1)))
    venv.reset(seed=0)
    for bad in (np.zeros((n, 2)), np.zeros((n + 1, 1)), np.zeros((1, n)), 0.5, np.zeros((n, 1, 1)), "volts",
                np.full((n, 1), 1 + 2j), [[{}]] * n):
        with pytest.raises(ValueError):
            venv.step(bad)
    a = np.ones((n, 1), np.float32)
    a[2, 0] = np.nan
    with pytest.raises(ValueError, match=r"env\(s\) \[2\]"):
        venv.step(a)
    a[2, 0] = 1.0
    a[[0, 3], 0] = [np.inf, -np.inf]
    obs, sig = venv.batch.obs, venv.batch.sig
    with pytest.raises(ValueError, match=r"\[0, 3\]"):
        venv.step(a)
    # the rejected steps changed nothing: the batch keeps its arrays, and the next step is that of
    # an env that never saw them
    assert venv.batch.obs is obs and venv.batch.sig is sig
    ref = QuarterCarMRVectorEnv(num_envs=n, info_keys=["voltage_cmd"])
    ref.reset(seed=0)
    # huge finite actions are clipped, not rejected
    out, ref_out = venv.step(np.full((n, 1), 1e308)), ref.step(np.full((n, 1), 1e308))
    for x, y in zip(out[:4], ref_out[:4]):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    _assert_same_vector_info(out[4], ref_out[4])
    assert np.all(out[4]["voltage_cmd"] == 5.0)
    _, _, _, _, info = venv.step([[1.0]] * n)  # lists are accepted
    assert np.all(info["voltage_cmd"] == 1.0)


def test_action_dtypes_and_layouts_load_the_same_values() -> None:
    # float32/float64 arrays go through the compiled copy (kernel.load_actions), other dtypes,
    # byte orders and lists through numpy: the kernel's buffer holds the same float64 values
    n = 7
    venv = QuarterCarMRVectorEnv(num_envs=n, **SHORT)
    venv.reset(seed=0)
    base = np.array([0.0, 0.5, 1.25, 2.0, 3.0, 4.75, 5.0])
    wide = np.zeros((n, 2))
    wide[:, 0] = base
    for a in (base, base[:, None], base.astype(np.float32)[:, None], base.astype(np.float32),
              base.astype(">f8")[:, None], base.astype(np.float16)[:, None], wide[:, :1], wide[:, 0],
              base.tolist(), np.array([0, 1, 1, 2, 3, 5, 5], np.int32)[:, None]):
        venv._load_actions(a)
        assert venv._act.dtype == np.float64
        assert np.array_equal(venv._act, np.asarray(a, dtype=np.float64).reshape(n)), a
    with pytest.raises(ValueError, match="shape"):
        venv._load_actions(np.zeros((n, 2), np.float32))
    with pytest.raises(ValueError, match="shape"):
        venv._load_actions(np.zeros(n + 1))


def test_parallel_chunks_cover_every_block_once() -> None:
    for nb in (1, 2, 15, 16, 17, 19, 1000, 1024):
        n_chunks = min(K.PARALLEL_CHUNKS, nb)
        ranges = [K.chunk_blocks(w, nb, n_chunks) for w in range(n_chunks)]
        assert ranges[0][0] == 0 and ranges[-1][1] == nb
        assert all(a[1] == b[0] for a, b in zip(ranges, ranges[1:]))  # contiguous, in order
        sizes = [hi - lo for lo, hi in ranges]
        assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


def test_parallel_equals_serial(monkeypatch: pytest.MonkeyPatch) -> None:
    from qcar_env import vector_env

    small = QuarterCarMRVectorEnv(num_envs=5, parallel=True)
    assert small._kernel is K.stepper(small.batch.variant, lean=True, uniform=True)  # small: serial (default info: lean)
    monkeypatch.setattr(vector_env, "PARALLEL_MIN_ENVS", 1)
    # less than a block; whole blocks only; more blocks than the parallel step's chunks (chunks of
    # one and of two blocks), the last one partial
    for n in (5, 2 * K.BLOCK, (K.PARALLEL_CHUNKS + 2) * K.BLOCK + 5):
        par = QuarterCarMRVectorEnv(num_envs=n, parallel=True, **MIXED)
        assert par._kernel is vector_env.parallel_kernel(par.batch.variant, par.batch.lean, par.batch.uniform,
                                                         par.batch.wk)
        assert par._kernel is not par.batch.stepper(parallel=False)
        actions = _actions(MIXED, 40, n)
        a = _vec_run(QuarterCarMRVectorEnv(num_envs=n, **MIXED), 8, actions)
        b = _vec_run(par, 8, actions)
        for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(a[1], b[1]):
            assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
            assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
            assert np.array_equal(i1["e_mr"], i2["e_mr"])


@pytest.mark.parametrize("threads", [1, 2], ids=["1 thread", "2 threads"])
def test_parallel_claims_step_every_block_once(monkeypatch: pytest.MonkeyPatch, threads: int) -> None:
    # the parallel step's threads claim its blocks (kernel.steppers._claimed_blocks): every block is
    # stepped exactly once per step, by one thread doing them all as by several, for a batch of
    # fewer blocks than chunks and one of more chunks than threads with a partial last block
    import numba

    from qcar_env import vector_env

    monkeypatch.setattr(vector_env, "PARALLEL_MIN_ENVS", 1)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        for n in (3 * K.BLOCK + 1, (2 * K.PARALLEL_CHUNKS + 3) * K.BLOCK + 7):
            cfg = {"episode_seconds": 100.0}  # no time limit within the run: step counts are steps
            par = QuarterCarMRVectorEnv(num_envs=n, parallel=True, **cfg)
            ser = QuarterCarMRVectorEnv(num_envs=n, **cfg)
            assert par._kernel is not ser._kernel
            par.reset(seed=2)
            ser.reset(seed=2)
            actions = np.random.default_rng(3).uniform(0.0, 5.0, (6, n, 1))
            for k, a in enumerate(actions):
                o1, r1, *_ = par.step(a)
                o2, r2, *_ = ser.step(a)
                assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
                # a block stepped twice would count two steps, one left out none
                assert np.all(par.batch.W[K.O_EPISODE + K.E_STEP] == k + 1)
    finally:
        numba.set_num_threads(before)


def test_pickle_and_render() -> None:
    venv = QuarterCarMRVectorEnv(num_envs=2, render_mode="rgb_array", **SHORT)
    venv.reset(seed=4)
    venv.step(np.ones((2, 1)))
    frame = venv.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    clone = pickle.loads(pickle.dumps(venv))
    a = np.full((2, 1), 3.0)
    for _ in range(25):  # across an autoreset
        o1, r1, *_ = venv.step(a)
        o2, r2, *_ = clone.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    venv.close()
    with pytest.warns(UserWarning, match="render_mode"):
        assert QuarterCarMRVectorEnv(num_envs=1).render() is None


def test_kernel_info_layout() -> None:
    # infos name every kernel signal, in order, plus tyre_lift_off
    assert INFO_SIGNALS[:-1] == K.SIGNALS and INFO_SIGNALS[-1] == "tyre_lift_off"
