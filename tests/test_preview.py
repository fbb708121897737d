"""Road preview (``EnvConfig.preview``): exact look-ahead of the road in every env form."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import qcar_env  # noqa: F401
from qcar_env import simulate
from qcar_env.config import EnvConfig

PREVIEW = [0.01, 0.05, 0.2, 0.5]
KW = dict(config="auto", preview=PREVIEW, episode_seconds=2.0)


def _steps(tau: float) -> int:
    return int(round(tau / 0.01))


@pytest.mark.parametrize("seed", [0, 7])
def test_single_env_preview_is_the_road_ahead_from_simulate(seed):
    env = gym.make("QuarterCarMR-v0", **KW)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    while True:
        obs, _, terminated, truncated, _ = env.step(np.array([1.0], np.float32))
        rows.append(obs)
        if terminated or truncated:
            break
    O = np.array(rows)
    cfg = env.unwrapped.config
    road = simulate(1.0, seed=seed, record="control", config=cfg, duration=3.0).road  # beyond the episode
    n = len(cfg.observation)
    assert env.unwrapped.obs_names[n:] == tuple(f"road_ahead_{t:g}" for t in PREVIEW)
    for j, tau in enumerate(PREVIEW):
        k = _steps(tau)
        np.testing.assert_array_equal(O[:, n + j], road[k:k + len(O)].astype(np.float32))


def test_preview_leaves_the_physics_unchanged():
    a = simulate(2.0, seed=3, config=EnvConfig.from_dict(KW))
    b = simulate(2.0, seed=3, config=EnvConfig.from_dict({**KW, "preview": []}))
    for name in ("z_s", "z_u", "force", "a_w", "road"):
        np.testing.assert_array_equal(a[name], b[name])


def test_vector_env_equals_single_env_over_autoresets():
    n, steps = 3, 450  # two autoresets per env (200-step episodes)
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=n, **KW)
    obs, _ = venv.reset(seed=11)
    V = [obs]
    acts = np.random.default_rng(0).uniform(0, 5, size=(steps, n, 1)).astype(np.float32)
    for k in range(steps):
        V.append(venv.step(acts[k])[0])
    V = np.array(V)
    for i in range(n):
        env = gym.make("QuarterCarMR-v0", **KW)
        o, _ = env.reset(seed=11 + i)
        S, done = [o], False
        for k in range(steps):
            if done:  # NEXT_STEP: the vector env's reset step
                o, _ = env.reset()
                done = False
            else:
                o, _, te, tr, _ = env.step(acts[k, i].astype(np.float32))
                done = te or tr
            S.append(o)
        np.testing.assert_array_equal(V[:, i], np.array(S))


def test_same_step_final_observation_keeps_the_finished_episodes_preview():
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, autoreset_mode="SameStep", **KW)
    env = gym.make("QuarterCarMR-v0", **KW)
    venv.reset(seed=5)
    o, _ = env.reset(seed=5)
    for _ in range(200):
        o, _, _, tr, _ = env.step(np.array([0.0], np.float32))
        obs, _, _, vtr, info = venv.step(np.zeros((2, 1)))
    assert tr and vtr[0]
    np.testing.assert_array_equal(info["final_obs"][0], o)
    o2, _ = env.reset()  # the next episode's first observation, preview of the new road
    np.testing.assert_array_equal(obs[0], o2)


def test_preview_noise_is_seeded_and_has_its_sd():
    kw = {**KW, "preview": [0.1 * k for k in range(1, 6)], "preview_noise": 0.01}
    exact = gym.make("QuarterCarMR-v0", **{**kw, "preview_noise": 0.0})
    noisy = [gym.make("QuarterCarMR-v0", **kw) for _ in range(2)]
    o0 = [exact.reset(seed=2)[0]] + [e.reset(seed=2)[0] for e in noisy]
    rows = [o0]
    for _ in range(150):
        rows.append([e.step(np.array([1.0], np.float32))[0] for e in (exact, *noisy)])
    R = np.array(rows)
    np.testing.assert_array_equal(R[:, 1], R[:, 2])  # same seed, same noise
    d = (R[:, 1, 9:] - R[:, 0, 9:]).ravel()
    assert 0.008 < d.std() < 0.012 and abs(d.mean()) < 0.002
    np.testing.assert_array_equal(R[:, 1, :9], R[:, 0, :9])  # the signals' own values untouched


@pytest.mark.parametrize("bad, match", [
    ({"preview": [0.015]}, "whole number of control steps"),
    ({"preview": [0.2, 0.1]}, "increase"),
    ({"preview": [-0.1]}, "look-ahead times must be in"),
    ({"preview": "0.1"}, "list of look-ahead times"),
    ({"preview": ["abc"]}, "list of look-ahead times"),
    ({"preview": [], "preview_noise": 0.01}, "preview_noise is set"),
    ({"preview": [0.1], "preview_noise": -1.0}, "preview_noise"),
])
def test_bad_preview_arguments_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig.from_dict({**KW, **bad})


def test_registered_preview_env_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("QuarterCarMRAutoPreview-v0")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (19,)
    assert env.unwrapped.config.preview == tuple(round(0.05 * k, 2) for k in range(1, 11))
    auto = EnvConfig.from_dict(config="auto")
    assert env.unwrapped.config.reward == auto.reward and env.unwrapped.config.damper == auto.damper
