"""Property-based tests (hypothesis) of configs, road specs and actions.

Valid inputs step with finite observations and rewards, or terminate with ``info["error"]``;
invalid ones raise ValueError naming the field. The generated envs share the default env's
compiled kernel (the Bouc-Wen damper with n = 2, a plain plant, no randomisation, no W_k
signal: ``batch.lean``, ``batch.uniform``), so that no example compiles another one; the
randomisation properties stop at the episode draw (``batch.draw_episode``), before a kernel.
"""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from qcar_env.batch import draw_episode
from qcar_env.checks import ANY, FLAG, damper_bounds
from qcar_env.config import REWARD_BOUNDS, EnvConfig
from qcar_env.dampers import make_damper
from qcar_env.env import QuarterCarMREnv
from qcar_env.params import VEHICLE_BOUNDS, VehicleParams
from qcar_env.roads import iso8608
from qcar_env.roads.spec import BUILDERS, METHODS

#: few examples, no deadline (a loaded machine), the same examples in every run (CI)
FEW = settings(max_examples=40, deadline=None, derandomize=True, database=None,
               suppress_health_check=[HealthCheck.too_slow])


def _log(lo: float, hi: float):
    """Floats spread over decades in [lo, hi]."""
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


# physical ranges within the bounds (VEHICLE_BOUNDS, checks.DAMPER_BOUNDS, REWARD_BOUNDS); the
# vehicle has neither lift-off nor end stops and the damper keeps n = 2 (the default's kernel)
VEHICLE = st.fixed_dictionaries({}, optional={
    "m_s": _log(50.0, 5000.0), "m_u": _log(5.0, 500.0), "k_s": _log(1e3, 2e5), "k_u": _log(1e4, 1e6),
    "c_s": st.floats(0.0, 5000.0), "c_u": st.floats(0.0, 2e4), "c_s_semi_active": st.none() | st.floats(0.0, 3000.0),
    "g": st.floats(0.0, 20.0)})
DAMPER = st.fixed_dictionaries({"model": st.just("bouc_wen")}, optional={
    "gamma": _log(1e-2, 1e5), "beta": st.floats(-10.0, 10.0), "a": st.floats(0.0, 5.0), "k0": st.floats(-1e3, 1e4),
    "c0a": st.floats(0.0, 1e4), "c0b": st.floats(0.0, 2e3), "alpha_a": st.floats(0.0, 5e4),
    "alpha_b": st.floats(0.0, 1e5), "f0": st.floats(-100.0, 100.0)})
REWARD = st.fixed_dictionaries({}, optional={
    "w_z": st.floats(0.0, 10.0), "z_ref": _log(1e-3, 1.0), "w_a": st.floats(0.0, 10.0), "a_ref": _log(1e-2, 10.0),
    "w_travel": st.floats(0.0, 10.0), "travel_limit": _log(1e-3, 1.0), "w_voltage": st.floats(0.0, 10.0)})
TIMING = st.sampled_from([{"control_dt": 0.01, "sim_dt": 0.001}, {"control_dt": 0.01, "sim_dt": 0.002},
                          {"control_dt": 0.02, "sim_dt": 0.001}, {"control_dt": 0.005, "sim_dt": 0.005}])

_SEED = st.integers(0, 2**53 - 1)
_ISO = {"class": st.sampled_from(list(iso8608.CLASS_GD0)), "speed": st.floats(1.0, 40.0),
        "method": st.sampled_from(METHODS), "bound": st.sampled_from(list(iso8608.BOUND_FACTOR)),
        "gd0": st.none() | _log(1e-7, 1e-3), "n_waves": st.integers(1, 50), "seed": _SEED}
_OBSTACLE = {"height": st.floats(0.001, 0.2), "length": st.floats(0.05, 5.0), "speed": st.floats(0.5, 40.0),
             "position": st.floats(0.0, 5.0),
             "base": st.none() | st.fixed_dictionaries({}, optional={k: _ISO[k] for k in ("class", "method", "seed")})}
#: kind -> the keys of a valid spec, each optional (its default then)
ROAD_KEYS: dict[str, dict] = {
    "flat": {},
    "sine": {"amplitude": st.floats(1e-4, 0.2), "frequency": st.floats(0.05, 40.0), "phase": st.floats(-7.0, 7.0)},
    "step": {"height": st.floats(1e-4, 0.2), "t0": st.floats(0.0, 0.2), "rise_time": st.floats(1e-3, 0.5)},
    "white_noise": {"amplitude": st.floats(1e-4, 0.2), "sample_time": st.floats(1e-3, 0.1), "seed": _SEED},
    "sine_noise": {"amplitude": st.floats(1e-4, 0.2), "frequency": st.floats(0.05, 40.0),
                   "phase": st.floats(-7.0, 7.0), "noise_std": st.floats(1e-4, 0.05),
                   "sample_time": st.floats(1e-3, 0.1), "seed": _SEED},
    "iso8608": _ISO,
    "bump": _OBSTACLE,
    "pothole": _OBSTACLE,
    "speed_hump": _OBSTACLE,
}
ROAD = st.sampled_from(sorted(ROAD_KEYS)).flatmap(
    lambda kind: st.fixed_dictionaries({"kind": st.just(kind)}, optional=ROAD_KEYS[kind]))
#: a road spec's keys that must be numbers > 0 or >= 0
ROAD_POSITIVE = {"amplitude", "frequency", "height", "rise_time", "sample_time", "noise_std", "speed", "length"}
ROAD_NON_NEGATIVE = {"t0", "position"}


@functools.cache
def _flat_env() -> QuarterCarMREnv:
    return QuarterCarMREnv(road="flat", info_keys=())


def _actions(env: QuarterCarMREnv, n: int):
    """Action sequences of n steps over the box, its bounds and beyond (clipped)."""
    lo, hi = float(env.action_space.low[0]), float(env.action_space.high[0])
    one = st.sampled_from([lo, hi]) | st.floats(lo - 1.0, hi + 1.0)
    return st.lists(one, min_size=n, max_size=n)


def _run(env: QuarterCarMREnv, actions, seed: int = 0) -> None:
    """Reset and step through ``actions`` (arrays of both float dtypes, and Python floats): every
    observation in the space and every reward finite; a termination carries ``info["error"]``."""
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for k, a in enumerate(actions):
        action = (np.array([a], np.float32), np.array([a]), a)[k % 3]
        obs, reward, terminated, truncated, info = env.step(action)
        assert obs.dtype == np.float32 and np.isfinite(obs).all() and env.observation_space.contains(obs)
        assert isinstance(reward, float) and math.isfinite(reward)
        if terminated:
            assert isinstance(info["error"], str) and info["error"]
            return
        assert "error" not in info
        if truncated:
            return


@FEW
@given(vehicle=VEHICLE, damper=DAMPER, reward=REWARD, timing=TIMING, normalized=st.booleans(), data=st.data())
def test_valid_configs_step_finitely_or_terminate_with_an_error(vehicle, damper, reward, timing, normalized, data):
    env = QuarterCarMREnv(vehicle=vehicle, damper=damper, reward=reward, normalized_action=normalized,
                          road="paper_sine_2.1", episode_seconds=0.2, **timing)
    # the default env's kernel (no compilation per example)
    assert env._batch.variant == _flat_env()._batch.variant and env._batch.lean and env._batch.uniform
    _run(env, data.draw(_actions(env, env.config.max_episode_steps)))


@FEW
@given(road=ROAD, seed=st.integers(0, 2**32 - 1), data=st.data())
def test_road_specs_of_every_kind_step_finitely(road, seed, data):
    env = QuarterCarMREnv(road=road, episode_seconds=0.15, info_keys=["road"])
    _run(env, data.draw(_actions(env, 15)), seed)


def test_road_strategies_cover_every_kind():
    assert set(ROAD_KEYS) == set(BUILDERS)


def _bad_number(bound):
    """Values that ``bound`` refuses: the wrong type, non-finite, below its lower end."""
    out = [st.just(math.nan), st.just(-math.inf), st.text(max_size=3), st.booleans(), st.lists(st.floats(), max_size=2),
           st.dictionaries(st.text(max_size=2), st.floats(), max_size=1)]
    if not bound.inf:
        out.append(st.just(math.inf))
    if not bound.none:
        out.append(st.none())
    if bound.lo > -math.inf:
        out.append(st.floats(max_value=bound.lo, allow_nan=False, allow_infinity=False).filter(
            lambda v: not bound.admits(v)))
    return st.one_of(out)


def _bad_field(bounds):
    """(field, one bad value) of a field of ``bounds`` (flags aside)."""
    keys = sorted(k for k, b in bounds.items() if b != FLAG)
    return st.sampled_from(keys).flatmap(lambda k: _bad_number(bounds[k]).map(lambda v: (k, v)))


_DAMPER_BOUNDS = damper_bounds(make_damper("bouc_wen"))
BAD_FIELD = st.one_of(
    _bad_field(VEHICLE_BOUNDS).map(lambda kv: ({"vehicle": {kv[0]: kv[1]}}, f"vehicle.{kv[0]}")),
    _bad_field(_DAMPER_BOUNDS).map(
        lambda kv: ({"damper": {"model": "bouc_wen", kv[0]: kv[1]}}, f"damper.{kv[0]}")),
    _bad_field(REWARD_BOUNDS).map(lambda kv: ({"reward": {kv[0]: kv[1]}}, f"reward.{kv[0]}")),
    st.sampled_from(["control_dt", "sim_dt", "episode_seconds"]).flatmap(
        lambda k: st.one_of(st.just(math.nan), st.just(0.0), st.floats(max_value=0.0), st.text(max_size=3),
                            st.none()).map(lambda v: ({k: v}, k))),
)


@FEW
@given(case=BAD_FIELD)
def test_bad_field_values_raise_naming_the_field(case):
    kwargs, path = case
    with pytest.raises(ValueError, match=re.escape(path)):
        EnvConfig.from_dict(**kwargs)


_NAME = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
_GROUPS = {"vehicle": ({}, ["preset", *VEHICLE_BOUNDS]), "damper": ({"model": "bouc_wen"}, ["model", *_DAMPER_BOUNDS]),
           "reward": ({}, list(REWARD_BOUNDS))}


@FEW
@given(group=st.sampled_from(sorted(_GROUPS)), key=_NAME)
def test_unknown_keys_raise_naming_the_path_and_the_valid_keys(group, key):
    base, valid = _GROUPS[group]
    assume(key not in valid)
    with pytest.raises(ValueError, match=re.escape(f"{group}.{key}") + ".*valid keys: " + re.escape(str(valid))):
        EnvConfig.from_dict(**{group: {**base, key: 1.0}})


def _no_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return True
    return False


@FEW
@given(key=st.sampled_from(sorted(ROAD_POSITIVE | ROAD_NON_NEGATIVE)), data=st.data())
def test_bad_road_values_raise_naming_the_key(key, data):
    kind = next(k for k in sorted(ROAD_KEYS) if key in ROAD_KEYS[k])
    valid = (lambda v: v > 0) if key in ROAD_POSITIVE else (lambda v: v >= 0)
    bad = data.draw(st.one_of(st.just(math.nan), st.just(math.inf), st.text(max_size=3).filter(_no_number),
                              st.floats(max_value=0.0, allow_nan=False).filter(lambda v: not valid(v))))
    with pytest.raises(ValueError, match=re.escape(key)):
        EnvConfig.from_dict(road={"kind": kind, key: bad})


@FEW
@given(kind=st.sampled_from(sorted(ROAD_KEYS)), key=_NAME)
def test_unknown_road_keys_raise_listing_the_valid_ones(kind, key):
    assume(key not in ROAD_KEYS[kind] and key != "kind")
    with pytest.raises(ValueError, match=re.escape(repr(key)) + ".*valid keys"):
        EnvConfig.from_dict(road={"kind": kind, key: 1.0})


_SCALED = [("vehicle", k, b) for k, b in VEHICLE_BOUNDS.items() if b not in (ANY, FLAG)
           and isinstance(getattr(VehicleParams(), k), float)] + \
          [("damper", k, b) for k, b in _DAMPER_BOUNDS.items() if k != "n"]


@FEW
@given(case=st.sampled_from(_SCALED), lo=st.floats(-2.0, 3.0), width=st.floats(0.0, 2.0),
       dist=st.sampled_from(["uniform", "choice"]), seed=st.integers(0, 2**32 - 1))
def test_randomize_is_accepted_exactly_when_its_whole_range_is_valid(case, lo, width, dist, seed):
    group, key, bound = case
    nominal = getattr(VehicleParams() if group == "vehicle" else make_damper("bouc_wen"), key)
    hi = lo + width
    valid = bound.admits(nominal * lo) and bound.admits(nominal * hi)
    rnd = {group: {key: {"uniform": [lo, hi]} if dist == "uniform" else {"choice": [hi, lo]}}}
    if not valid:
        with pytest.raises(ValueError, match=re.escape(f"randomize.{group}.{key}")):
            EnvConfig.from_dict(randomize=rnd)
        return
    cfg = EnvConfig.from_dict(randomize=rnd)
    _, info = draw_episode(cfg, np.random.default_rng(seed), "flat", row=False)  # the draw a reset makes
    assert bound.admits(info[group][key])


@FEW
@given(action=st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf]).map(lambda v: np.array([v], np.float32)),
    st.sampled_from([math.nan, math.inf]).map(float),
    st.lists(st.floats(0.0, 5.0), min_size=2, max_size=4).map(np.array),
    st.just(np.zeros((1, 1))), st.just(np.zeros(0)), st.text(max_size=2), st.just(np.array(["1"]))))
def test_bad_actions_raise_and_the_episode_goes_on(action):
    env = _flat_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    obs, reward, terminated, truncated, _ = env.step(np.array([1.0], np.float32))
    assert np.isfinite(obs).all() and math.isfinite(reward) and not terminated

