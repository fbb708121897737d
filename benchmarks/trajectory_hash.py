"""One sha256 per established config over a long run's observations, rewards, flags and info
signals, to show that a change of the kernel leaves the trajectories bit for bit as they were.

    python benchmarks/trajectory_hash.py          # prints one line per config

Run it on two revisions and compare the lines. The info signals are hashed by name from a fixed
list (those every revision has), so that a revision that adds signals still compares.
"""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np

import qcar_env  # noqa: F401  (registers the envs)

#: the info signals hashed, by name, where an info holds them
KEYS = ("z_s", "dz_s", "z_u", "dz_u", "ddz_s", "voltage", "road", "force", "tyre_force", "t", "ddz_u", "travel",
        "dtravel", "contact_force", "droad", "damper_state_0", "damper_state_1", "e_road", "e_visc", "e_mr",
        "e_stored", "voltage_cmd", "tyre_lift_off")

SINGLE = {
    "default": dict(id="QuarterCarMR-v0"),
    "default_all": dict(id="QuarterCarMR-v0", info_keys="all"),
    "spencer": dict(id="QuarterCarMRSpencer-v0"),
    "bingham_sprung_lag_all": dict(id="QuarterCarMR-v0", damper="bingham", damper_input="sprung", voltage_lag=50.0,
                                   info_keys="all"),
    "passenger_dahl_all": dict(id="QuarterCarMR-v0", vehicle="passenger", damper="dahl", info_keys="all"),
    "lugre_noise": dict(id="QuarterCarMR-v0", damper="lugre", obs_noise={"z_s": 0.001}),
}
VECTOR = {
    "vec_default_serial": dict(id="QuarterCarMR-v0", parallel=False),
    "vec_default_parallel": dict(id="QuarterCarMR-v0", parallel=True),
    "vec_spencer_all_parallel": dict(id="QuarterCarMRSpencer-v0", parallel=True, info_keys="all"),
    "vec_randomized": dict(id="QuarterCarMR-v0", randomize={"vehicle": {"m_s": {"uniform": [0.8, 1.2]}}}),
}


def _update(h: "hashlib._Hash", obs, reward, terminated, truncated, info) -> None:
    h.update(np.ascontiguousarray(obs, dtype=np.float32).tobytes())
    h.update(np.asarray(reward, dtype=np.float64).tobytes())
    h.update(np.asarray(terminated, dtype=bool).tobytes())
    h.update(np.asarray(truncated, dtype=bool).tobytes())
    for k in KEYS:
        if k in info:
            h.update(k.encode())
            h.update(np.asarray(info[k], dtype=np.float64).tobytes())


def single(kwargs: dict, steps: int = 2500) -> str:
    kwargs = dict(kwargs)
    env = gym.make(kwargs.pop("id"), **kwargs)
    rng = np.random.default_rng(0)
    h = hashlib.sha256()
    obs, _ = env.reset(seed=0)
    h.update(obs.tobytes())
    episode = 0
    for _ in range(steps):
        out = env.step(rng.uniform(0.0, env.unwrapped.v_max, 1))
        _update(h, *out)
        if out[2] or out[3] or rng.random() < 0.002:
            episode += 1
            obs, _ = env.reset(seed=episode)
            h.update(obs.tobytes())
    return h.hexdigest()


def vector(kwargs: dict, n: int = 200, steps: int = 260) -> str:
    kwargs = dict(kwargs)
    venv = gym.make_vec(kwargs.pop("id"), num_envs=n, episode_seconds=1.0, **kwargs)
    rng = np.random.default_rng(0)
    h = hashlib.sha256()
    obs, _ = venv.reset(seed=0)
    h.update(obs.tobytes())
    v_max = venv.single_action_space.high[0]
    for _ in range(steps):
        out = venv.step(rng.uniform(0.0, v_max, (n, 1)).astype(np.float32))
        _update(h, *out)
    return h.hexdigest()


def main() -> None:
    for name, kw in SINGLE.items():
        print(f"{name:28s} {single(kw)}", flush=True)
    for name, kw in VECTOR.items():
        print(f"{name:28s} {vector(kw)}", flush=True)


if __name__ == "__main__":
    main()
