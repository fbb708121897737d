"""Gymnasium conventions and the config's errors: the spec's time limit, the lift-off info key,
and ValueErrors naming every bad vehicle / damper / reward / randomize value."""

from __future__ import annotations

import copy
import math
import pickle
import re
from dataclasses import fields

import gymnasium as gym
import numpy as np
import pytest

import qcar_env
from qcar_env.checks import ANY, DAMPER_BOUNDS, FLAG, damper_bounds
from qcar_env.config import DEFAULT_INFO_KEYS, LIFT_OFF, REWARD_BOUNDS, EnvConfig, RewardWeights, default_info_keys
from qcar_env.dampers import DAMPERS, make_damper
from qcar_env.env import QuarterCarMREnv
from qcar_env.params import VEHICLE_BOUNDS, VehicleParams

A = np.array([1.0], np.float32)


# ------------------------------------------------------------------------ spec.max_episode_steps
@pytest.mark.parametrize("env_id", list(qcar_env.ENV_IDS))
def test_spec_states_the_env_s_own_time_limit_without_a_wrapper(env_id):
    env = gym.make(env_id)
    assert env.unwrapped is env  # no TimeLimit (nor any wrapper)
    assert env.spec.max_episode_steps == env.config.max_episode_steps == 1000
    assert env.spec.id == env_id and env.spec.kwargs == gym.spec(env_id).kwargs
    assert gym.spec(env_id).max_episode_steps is None  # the registry's spec is left as it was


@pytest.mark.parametrize("kwargs, steps", [
    ({"episode_seconds": 2.5}, 250),
    ({"episode_seconds": 0.3, "control_dt": 0.02}, 15),
    ({"control_dt": 0.005}, 2000),
])
def test_spec_follows_episode_seconds_and_control_dt(kwargs, steps, tmp_path):
    assert gym.make("QuarterCarMR-v0", **kwargs).spec.max_episode_steps == steps
    path = tmp_path / "c.yaml"
    path.write_text("".join(f"{k}: {v}\n" for k, v in kwargs.items()))
    assert gym.make("QuarterCarMRSpencer-v0", config=str(path)).spec.max_episode_steps == steps
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    assert venv.spec.max_episode_steps == venv.max_episode_steps == steps


def test_the_env_truncates_at_its_spec_s_max_episode_steps():
    env = gym.make("QuarterCarMR-v0", road="flat", episode_seconds=0.07, info_keys=())
    env.reset(seed=0)
    flags = [env.step(A)[2:4] for _ in range(env.spec.max_episode_steps)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_max_episode_steps_of_gym_make_still_adds_a_time_limit_saying_it():
    env = gym.make("QuarterCarMR-v0", max_episode_steps=7)
    assert isinstance(env, gym.wrappers.TimeLimit)
    assert env.spec.max_episode_steps == 7 and env.unwrapped.spec.max_episode_steps == 1000
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, max_episode_steps=7)
    assert venv.spec.max_episode_steps == venv.max_episode_steps == 7
    # a spec with its limit makes an env of the same episodes (gymnasium then adds a TimeLimit)
    again = gym.make(gym.make("QuarterCarMR-v0", episode_seconds=0.5).spec)
    assert again.spec.max_episode_steps == 50 and again.unwrapped.config.max_episode_steps == 50


def test_spec_survives_pickle_and_deepcopy_and_the_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("QuarterCarMR-v0", episode_seconds=0.5, normalized_action=True)
    for other in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert other.spec == env.spec and other.spec.max_episode_steps == 50
    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, episode_seconds=0.5)
    assert pickle.loads(pickle.dumps(venv)).spec == venv.spec
    check_env(env)
    assert QuarterCarMREnv().spec is None  # made directly: no spec, as gymnasium's envs
    env.unwrapped.spec = None
    assert env.spec is None


# ------------------------------------------------------------------------ tyre_lift_off info key
def test_lift_off_is_a_default_info_key_of_a_vehicle_with_lift_off():
    assert EnvConfig().info_keys == DEFAULT_INFO_KEYS
    passenger = EnvConfig.from_dict(vehicle="passenger")
    assert passenger.info_keys == (*DEFAULT_INFO_KEYS, LIFT_OFF) == default_info_keys(True)
    assert EnvConfig.from_dict(vehicle="passenger", info_keys="default") == passenger
    assert EnvConfig.from_dict(vehicle={"tyre_lift_off": True}).info_keys == default_info_keys(True)
    assert EnvConfig.from_dict(passenger.to_dict()) == passenger
    # explicit keys are kept as given; () is no keys
    assert EnvConfig.from_dict(vehicle="passenger", info_keys=list(DEFAULT_INFO_KEYS)).info_keys == DEFAULT_INFO_KEYS
    assert EnvConfig.from_dict(vehicle="passenger", info_keys=()).info_keys == ()
    env = QuarterCarMREnv(vehicle="passenger", damper="spencer", road="bump")
    assert set(env.reset(seed=0)[1]) == {*DEFAULT_INFO_KEYS, LIFT_OFF, "road_spec"}
    info = env.step(A)[4]
    assert list(info) == [*DEFAULT_INFO_KEYS, LIFT_OFF] and info[LIFT_OFF] is False
    assert QuarterCarMREnv(vehicle="passenger", damper="spencer", info_keys=()).reset(seed=0)[1].keys() == {"road_spec"}


def test_lift_off_default_info_key_in_the_vector_env_and_the_sb3_adapter():
    from qcar_env.sb3 import SB3VecEnv

    venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, vehicle="passenger", damper="spencer", road="bump")
    venv.reset(seed=0)
    info = venv.step(np.ones((2, 1), np.float32))[4]
    assert set(info) == {*DEFAULT_INFO_KEYS, LIFT_OFF, *("_" + k for k in (*DEFAULT_INFO_KEYS, LIFT_OFF))}
    assert info[LIFT_OFF].dtype == np.bool_ and info["_" + LIFT_OFF].all()
    sb3 = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2, vehicle="passenger", damper="spencer"))
    sb3.reset()
    sb3.step_async(np.ones((2, 1), np.float32))
    assert LIFT_OFF in sb3.step_wait()[3][0]
    plain = SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=2), info_keys="default")
    plain.reset()
    plain.step_async(np.ones((2, 1), np.float32))
    assert set(plain.step_wait()[3][0]) == {*DEFAULT_INFO_KEYS, "TimeLimit.truncated"}


def test_docstrings_say_lift_off_is_a_default_key():
    from qcar_env.sb3 import SB3VecEnv
    from qcar_env.vector_env import QuarterCarMRVectorEnv

    for doc in (QuarterCarMREnv.__doc__, QuarterCarMRVectorEnv.__doc__, SB3VecEnv.__doc__):
        assert re.search(r"tyre_lift_off``? for a vehicle with tyre lift-off", " ".join(doc.split())), doc[:80]


# ------------------------------------------------------------------------ errors naming the field
def _bad_values(bound):
    """Values outside ``bound`` (a ``checks.Bound`` or ``FLAG``), each of a kind it must refuse."""
    if bound == FLAG:
        return ["yes", 1, None]
    out = ["abc", "1e3", [1.0], True, math.nan, -math.inf]
    if not bound.inf:
        out.append(math.inf)
    if not bound.none:
        out.append(None)
    if bound.lo > -math.inf:
        out.append(bound.lo - 1.0)
        if bound.strict:
            out.append(bound.lo)
    return out


def _raises_naming(path, make, bound):
    """Each bad value of ``bound`` raises ValueError from ``make(value)`` naming ``path``."""
    for value in _bad_values(bound):
        with pytest.raises(ValueError, match=re.escape(f"{path} must be")):
            make(value)


@pytest.mark.parametrize("field", list(VEHICLE_BOUNDS))
def test_bad_vehicle_value_names_its_field(field):
    bound = VEHICLE_BOUNDS[field]
    _raises_naming(f"vehicle.{field}", lambda v: EnvConfig.from_dict(vehicle={"preset": "passenger", field: v}), bound)
    _raises_naming(f"VehicleParams.{field}", lambda v: VehicleParams(**{field: v}), bound)


@pytest.mark.parametrize("model, field", [(m, f.name) for m in DAMPERS for f in fields(make_damper(m))])
def test_bad_damper_value_names_its_field(model, field):
    _raises_naming(f"damper.{field}", lambda v: EnvConfig.from_dict(damper={"model": model, field: v}),
                   damper_bounds(make_damper(model))[field])


@pytest.mark.parametrize("model", list(DAMPERS))
def test_a_bad_damper_object_is_refused_and_every_model_has_bounds(model):
    params = make_damper(model)
    assert set(DAMPER_BOUNDS[model]) == {f.name for f in fields(params)}  # a new model needs its bounds
    if not fields(params):
        return
    name = fields(params)[0].name
    bad = copy.copy(params)
    object.__setattr__(bad, name, math.nan)  # (the classes check only some of their fields themselves)
    with pytest.raises(ValueError, match=re.escape(f"damper.{name} must be")):
        EnvConfig(damper=bad)


@pytest.mark.parametrize("field", list(REWARD_BOUNDS))
def test_bad_reward_value_names_its_field(field):
    _raises_naming(f"reward.{field}", lambda v: EnvConfig.from_dict(reward={field: v}), REWARD_BOUNDS[field])
    _raises_naming(f"reward.{field}", lambda v: RewardWeights(**{field: v}), REWARD_BOUNDS[field])


@pytest.mark.parametrize("kwargs, path, choice", [
    ({"vehicle": {"mass": 3.0}}, "vehicle.mass", "m_s"),
    ({"vehicle": {"preset": "truck"}}, "vehicle.preset", "passenger"),
    ({"damper": {"model": "dahl", "rho2": 1.0}}, "damper.rho2", "rho"),
    ({"damper": {"model": "auto_mr", "c0": 1.0}}, "damper.c0", "c0a"),
    ({"reward": {"w_q": 1.0}}, "reward.w_q", "w_z"),
    ({"randomize": {"vehicle": {"mass": {"uniform": [0.9, 1.1]}}}}, "randomize.vehicle.mass", "m_s"),
    ({"randomize": {"vehicle": {"tyre_lift_off": {"choice": [0.0, 1.0]}}}}, "randomize.vehicle.tyre_lift_off", "k_u"),
    ({"randomize": {"damper": {"rho": {"uniform": [0.9, 1.1]}}}}, "randomize.damper.rho", "alpha_b"),
])
def test_unknown_key_names_its_path_and_the_valid_keys(kwargs, path, choice):
    with pytest.raises(ValueError, match=re.escape(path) + ".*valid.*" + choice):
        EnvConfig.from_dict(**kwargs)


@pytest.mark.parametrize("kwargs, needle", [
    ({"reward": 5}, "reward must be a mapping"),
    ({"vehicle": 5}, "vehicle must be"),
    ({"randomize": [1]}, "randomize must be a mapping"),
    ({"randomize": {"vehicle": 5}}, "randomize.vehicle must be a mapping"),
    ({"damper": {"model": 3}}, "damper.model must be"),
    ({"control_dt": "abc"}, "control_dt must be"),
    ({"v_max": math.nan}, "v_max must be"),
    ({"normalized_action": "yes"}, "normalized_action must be"),
    ({"obs_noise": {"z_s": -1.0}}, "obs_noise.z_s must be"),
    # the classes' own cross-field checks, named by the group
    ({"damper": {"model": "variable", "c_min": 5000.0}}, "damper: VariableParams.c_max must be >= c_min"),
    ({"damper": {"model": "spencer", "n": 3.0}}, "damper: SpencerParams needs n = 2"),
])
def test_bad_structure_names_the_argument(kwargs, needle):
    with pytest.raises(ValueError, match=re.escape(needle)):
        EnvConfig.from_dict(**kwargs)


def test_the_config_takes_parameter_objects():
    with pytest.raises(ValueError, match="vehicle must be VehicleParams"):
        EnvConfig(vehicle="passenger")
    with pytest.raises(ValueError, match="damper must be damper parameters"):
        EnvConfig(damper="spencer")


def _scaled_fields(group):
    """(parameter, its nominal value, bound) of every randomisable parameter with a lower bound
    and a value other than 0 (a factor of any sign keeps 0 and the unbounded parameters valid)."""
    if group == "vehicle":
        params, bounds = VehicleParams(), VEHICLE_BOUNDS
    else:
        params = make_damper("bouc_wen")
        bounds = damper_bounds(params)
    return [(k, getattr(params, k), b) for k, b in bounds.items() if b not in (ANY, FLAG)
            and isinstance(getattr(params, k), float) and getattr(params, k) != 0.0]


@pytest.mark.parametrize("group, field, nominal, bound",
                         [(g, *case) for g in ("vehicle", "damper") for case in _scaled_fields(g)])
def test_randomize_range_is_checked_over_its_whole_range(group, field, nominal, bound):
    path = re.escape(f"randomize.{group}.{field}")
    ok = EnvConfig.from_dict(randomize={group: {field: {"uniform": [0.5, 1.5]}}})
    assert ok.randomize[group][field] == {"uniform": [0.5, 1.5]}
    # a factor range or choice that reaches an invalid value at its low end, or a non-finite factor
    for value in ({"uniform": [-1.0, 1.5]}, {"choice": [1.0, -0.5]}, {"uniform": [math.nan, 1.0]},
                  {"uniform": [1.0, math.inf]}, {"choice": ["a"]}, -2.0):
        with pytest.raises(ValueError, match=path):
            EnvConfig.from_dict(randomize={group: {field: value}})
    # a range down to 0: valid where the bound admits 0 (of a finite value)
    zero = {group: {field: {"uniform": [0.0, 1.0]}}}
    if bound.admits(nominal * 0.0):
        EnvConfig.from_dict(randomize=zero)
    else:
        with pytest.raises(ValueError, match=path + r": the scale factor 0 gives"):
            EnvConfig.from_dict(randomize=zero)


def test_randomize_checks_the_parameters_cross_field_rules_at_the_range_s_corners():
    # c_min up to 20 x 300 = 6000 N s/m > c_max = 4000: invalid at that end of the range
    with pytest.raises(ValueError, match=r"randomize\.damper: the scale factors can give .*c_max must be >= c_min"):
        EnvConfig.from_dict(damper="variable", randomize={"damper": {"c_min": {"uniform": [1.0, 20.0]}}})
    EnvConfig.from_dict(damper="variable", randomize={"damper": {"c_min": {"uniform": [0.5, 10.0]}}})
    with pytest.raises(ValueError, match=r"randomize\.damper: .*gamma = beta"):
        EnvConfig.from_dict(damper="spencer", randomize={"damper": {"gamma": {"uniform": [0.9, 1.1]}}})
    # a constant factor is checked like a range
    with pytest.raises(ValueError, match=r"randomize\.vehicle\.k_s"):
        EnvConfig.from_dict(randomize={"vehicle": {"k_s": 0.0}})
