"""Stable-Baselines3 adapter: the native vector env as an SB3 ``VecEnv``.

SB3 does not accept a Gymnasium ``VectorEnv`` (its ``_patch_env`` only takes a ``gym.Env``), so
:class:`SB3VecEnv` wraps :class:`~qcar_env.vector_env.QuarterCarMRVectorEnv` in SB3's own
vectorised API: one compiled kernel call per step for all envs, instead of ``DummyVecEnv``'s
Python loop over N single envs::

    from stable_baselines3 import PPO
    from qcar_env.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(64)                       # or SB3VecEnv(gymnasium.make_vec("QuarterCarMR-v0", 64))
    model = PPO("MlpPolicy", venv).learn(100_000)     # VecNormalize / VecMonitor wrap it as usual

SB3 semantics (those of ``DummyVecEnv``): ``step_wait`` returns ``(obs, rewards, dones, infos)``
with ``dones = terminated | truncated`` and finished envs already reset (the vector env is
switched to SAME_STEP autoreset); ``infos[i]`` is env i's step info (at a finished step: the
final step's signals, ``terminal_observation`` and, for a termination, ``error``);
``infos[i]["TimeLimit.truncated"] = truncated and not terminated``; the new episode's reset
info (signals and ``road_spec``) goes to ``reset_infos[i]``. ``reset()`` returns only the
observations; ``seed(s)`` (env i gets ``s + i``, as in the single env with ``seed=s + i``) and
``set_options({"road": spec})`` (or a list of N dicts) apply at the next ``reset()``.
Every array returned is a fresh copy.
"""

from __future__ import annotations

import itertools
import warnings
from typing import Any, Sequence

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from . import kernel as K
from .batch import divergence_message
from .config import ENERGY_SIGNALS, canonical_info_keys, every_info_key
from .env import info_builder, packed_rows, step_info_builder
from .vector_env import QuarterCarMRVectorEnv

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a :class:`QuarterCarMRVectorEnv`.

    Args:
        venv: the vector env, e.g. ``gymnasium.make_vec("QuarterCarMR-v0", num_envs=8)`` (made
            with any autoreset mode: the adapter switches it to SAME_STEP with
            ``venv.set_autoreset_mode``, so it now belongs to the adapter). Gymnasium vector
            wrappers are refused: the adapter drives the batch directly and would bypass them.
        info_keys: which per-step signals go into ``infos[i]`` (default: the vector env's
            ``info_keys``, as the single env's info; ``"default"``: ``config.DEFAULT_INFO_KEYS``,
            and ``tyre_lift_off`` for a vehicle with tyre lift-off; ``"all"``: all of
            ``kernel.SIGNALS`` and ``tyre_lift_off``). Building N dicts per step is the adapter's main Python cost:
            pass ``()`` or a short tuple when nothing reads them. Naming ``e_road``, ``e_visc``
            or ``e_mr`` switches the vector env to the kernel's full loop (``batch.lean``): the
            integrals count from the next step, over whole episodes after the next reset.
            ``TimeLimit.truncated``, ``terminal_observation`` and ``error``
            are always set; ``reset_infos`` are the single env's reset infos (the env's
            ``info_keys`` apply to them, this argument does not).

    Attributes are shared by the batch: ``get_attr(name)`` returns the vector env's attribute
    once per index (``np_random``: each env's generator); ``set_attr`` sets it on the vector env
    (all indices only); ``env_method(name, ...)`` calls the vector env's method once and
    returns its result once per index; ``env_is_wrapped`` is False (no Gymnasium wrappers).
    ``render()``/``get_images()`` show env 0.
    """

    def __init__(self, venv: QuarterCarMRVectorEnv, info_keys: Sequence[str] | str | None = None) -> None:
        base = getattr(venv, "unwrapped", venv)
        if not isinstance(base, QuarterCarMRVectorEnv):
            raise TypeError(f"SB3VecEnv needs a QuarterCarMRVectorEnv (gymnasium.make_vec('QuarterCarMR-v0', ...)), "
                            f"got {type(venv).__name__}")
        if base is not venv:
            raise ValueError(f"SB3VecEnv drives the batch directly and would bypass the wrappers of {venv}; "
                             "pass the unwrapped vector env and use SB3's VecEnvWrappers instead")
        keys = canonical_info_keys(base.config.info_keys if info_keys is None else info_keys,
                                   base.config.vehicle.tyre_lift_off)
        self._reset_info = info_builder(base.config.info_keys)  # the single env's reset info
        base.set_autoreset_mode(AutoresetMode.SAME_STEP)
        if any(k in ENERGY_SIGNALS for k in keys):
            base.use_full_loop()  # the adapter reports an energy integral
        # (W_k signals named here that the env does not compute; with "all" they are 0, as in the env)
        wk = [] if info_keys is None or every_info_key(info_keys) else [k for k in keys if k in K.WK_SIGNALS]
        if wk and not base.batch.wk:
            raise ValueError(f"info_keys names the W_k signals {wk}, which this vector env does not compute; "
                             "name them in the env's own info_keys (gym.make_vec(..., info_keys=[...]))")
        self.venv = base
        self.render_mode = base.render_mode  # VecEnv.__init__ reads it through get_attr
        self._info_keys = keys
        self._info_rows = packed_rows(keys)  # the signal rows that the step infos read
        self._step_info = step_info_builder(keys)
        self._actions: np.ndarray | None = None
        super().__init__(base.num_envs, base.single_observation_space, base.single_action_space)

    # ------------------------------------------------------------------ reset / step
    def reset(self):
        v = self.venv
        roads = []
        for i, opts in enumerate(self._options):
            opts = opts or {}
            unknown = set(opts) - {"road"}
            if unknown:
                raise ValueError(f"unknown reset option(s) {sorted(unknown)} for env {i}; valid: ['road']")
            roads.append(opts.get("road"))
        road = roads if any(r is not None for r in roads) else None
        _, _, started = v.reset_envs(list(self._seeds), None if road is None else {"road": road})
        b = v.batch
        for i, row in enumerate(b.sig.T.tolist()):
            info = started[i]
            info.update(self._reset_info(row))
            self.reset_infos[i] = info
        self._reset_seeds()
        self._reset_options()
        return b.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        v = self.venv
        idx, started, _, _ = v.advance(self._actions)
        b = v.batch
        terminated = b.flags[K.FLAG_TERMINATED]
        truncated = b.flags[K.FLAG_TRUNCATED]
        dones = terminated | truncated
        rewards = b.out[K.OUT_REWARD].astype(np.float32)
        obs = b.obs  # a new array every step (Batch.renew in advance): no copy
        sig = b.sig
        if idx.size:  # finished envs report their final step; their reset goes to reset_infos
            sig = sig.copy()
            sig[:, idx] = b.final_sig[:, idx]
        time_limit = (truncated & ~terminated).tolist()
        # one generated dict display per env (``env.step_info_builder``) of its signals
        rows = sig[self._info_rows].T.tolist() if self._info_rows else itertools.repeat(None)
        infos = list(map(self._step_info, rows, time_limit))
        if idx.size:
            for m, i in enumerate(idx.tolist()):
                info = infos[i]
                info["terminal_observation"] = b.final_obs[i].copy()
                if terminated[i]:
                    info["error"] = divergence_message(float(b.final_sig[K.G_T, i]))
                rinfo = started[m]
                rinfo.update(self._reset_info(b.sig[:, i].tolist()))
                self.reset_infos[i] = rinfo
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    # pickling: the info functions are generated (env.info_builder), so they are made again
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_reset_info"], state["_step_info"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._reset_info = info_builder(self.venv.config.info_keys)
        self._step_info = step_info_builder(self._info_keys)

    # ------------------------------------------------------------------ attributes
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        if attr_name == "np_random":
            gens = self.venv.np_random
            return [gens[i] for i in idx]
        value = getattr(self.venv, attr_name)
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        idx = list(self._get_indices(indices))
        if sorted(idx) != list(range(self.num_envs)):
            raise ValueError(f"attribute {attr_name!r} is shared by all {self.num_envs} envs of the batch: "
                             "set it for every index (indices=None)")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        idx = list(self._get_indices(indices))
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in idx]

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but get_images() needs 'rgb_array'.")
            return [None]
        return [self.venv.render()]

    def __repr__(self) -> str:
        return f"SB3VecEnv({self.venv!r})"


def make_sb3_vec_env(num_envs: int = 1, *, parallel: bool = False, info_keys: Sequence[str] | str | None = None,
                     seed: int | None = None, **env_kwargs: Any) -> SB3VecEnv:
    """``SB3VecEnv(gymnasium.make_vec("QuarterCarMR-v0", num_envs, ...))`` with SAME_STEP autoreset.

    ``env_kwargs`` are the single env's arguments; ``normalized_action`` defaults to True here
    (SB3 policies act in [-1, 1]; pass ``normalized_action=False`` for actions in volts).
    ``info_keys`` is the env's (so it selects the step and the reset infos alike).
    ``seed`` is applied at the first ``reset()`` (env i gets ``seed + i``).
    """
    env_kwargs.setdefault("normalized_action", True)
    if info_keys is not None:
        env_kwargs["info_keys"] = info_keys
    venv = gymnasium.make_vec("QuarterCarMR-v0", num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP,
                              parallel=parallel, **env_kwargs)
    sb3 = SB3VecEnv(venv)
    if seed is not None:
        sb3.seed(seed)
    return sb3
