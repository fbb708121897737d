"""qcar: quarter-car suspension with magneto-rheological dampers as Gymnasium environments.

``import qcar_env`` registers the ``QuarterCarMR*`` ids of :data:`ENV_IDS` (``QuarterCarMR-v0`` the paper's).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from . import _cache, _notice

_cache.check()  # before anything compiled is loaded from numba's cache
_notice.install()  # a line on stderr while a kernel compiles (a cold cache); nothing per step

from .config import EnvConfig, RewardWeights
from .params import VEHICLE_PRESETS, VehicleParams, make_vehicle

__version__ = "0.1.0"

__all__ = ["EnvConfig", "RewardWeights", "VehicleParams", "VEHICLE_PRESETS", "make_vehicle", "simulate",
           "Trajectory", "__version__"]


def __getattr__(name: str):
    # the simulation API compiles the kernel on first use; keep ``import qcar_env`` light
    if name in ("simulate", "Trajectory"):
        from . import simulation as _sim

        return getattr(_sim, name)
    raise AttributeError(name)


#: registered ids -> default env arguments. QuarterCarMR-v0 is the paper's setting (Table 1
#: quarter bus, Bouc-Wen damper at up to 5 V, random roads); QuarterCarMRSpencer-v0 the realistic
#: one (configs/env/spencer.yaml: passenger car, Spencer damper, 190 1/s current driver);
#: QuarterCarMRAuto-v0 the one for control research (configs/env/auto.yaml: passenger car, a
#: vehicle-scale MR damper, 15 ms current driver, the W_k-weighted comfort reward);
#: QuarterCarMRAutoPreview-v0 the same with a road preview of 0.05-0.5 s (configs/env/auto_preview.yaml).
#: QuarterCarMRRL-v0 and QuarterCarMRSpencerRL-v0 are the first two as the RL agents of
#: configs/agents/ train on them (configs/env/rl.yaml, spencer_rl.yaml): ids that need no env_kwargs,
#: which the RL Zoo leaves out of its evaluation env (docs/training.md).
ENV_IDS: dict[str, dict] = {"QuarterCarMR-v0": {}, "QuarterCarMRSpencer-v0": {"config": "spencer"},
                            "QuarterCarMRAuto-v0": {"config": "auto"},
                            "QuarterCarMRAutoPreview-v0": {"config": "auto_preview"},
                            "QuarterCarMRRL-v0": {"config": "rl"},
                            "QuarterCarMRSpencerRL-v0": {"config": "spencer_rl"}}

# gym.make adds no wrapper: the env truncates at its own ``episode_seconds`` (a registered
# max_episode_steps would add a TimeLimit that cut longer episodes short), raises ResetNeeded
# before its first reset (OrderEnforcing's check), and its test suite runs gymnasium's
# check_env, which the PassiveEnvChecker would repeat on the first reset and step;
# ``gym.make(id, max_episode_steps=n)`` and ``disable_env_checker=False`` still add them
for _id, _kwargs in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="qcar_env.env:QuarterCarMREnv",
            vector_entry_point="qcar_env.vector_env:QuarterCarMRVectorEnv",
            order_enforce=False,
            disable_env_checker=True,
            kwargs=_kwargs,
        )
