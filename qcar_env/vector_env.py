"""QuarterCarMR-v0 as a native Gymnasium vector env: N quarter cars in one :class:`~qcar_env.batch.Batch`.

``gymnasium.make_vec("QuarterCarMR-v0", num_envs=N)`` builds :class:`QuarterCarMRVectorEnv`
(the registered ``vector_entry_point``). One step is one compiled ``kernel.stepper(...)`` call for
the whole batch (and, with a road ``preview``, one compiled gather of the preview columns) (the finiteness check of the actions, sub-steps, action clipping, reward, time
limit, autoreset, observation write, the terminated, truncated and lift-off flags and the info's
masks); Python only checks the actions' shape and type, gives the kernel new output arrays
(returned without copies, the info's values as views of their rows) and refills the pending
next-episode spec of the (rare) envs that reset in that step.

Equivalence with the single env (tested): env ``i`` of ``reset(seed=s)`` produces exactly the
observations, rewards, terminations, truncations and info values of
``gymnasium.make("QuarterCarMR-v0")`` reset with ``seed=s + i`` and driven with the same actions,
over any number of episodes, when the single env is reset (without a seed) whenever it finishes,
as NEXT_STEP autoreset implies. This holds because each env has its own generator,
``gymnasium.utils.seeding.np_random(s + i)``, and draws its episodes in the same order as a
single env that resets repeatedly: at ``reset`` the current episode then the pending next one;
after every autoreset the following one.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _pcg64, kernel as K
from .batch import Batch, divergence_message, draw_episode, non_finite_error, single_spaces, spec_with_steps
from .config import INFO_SIGNALS, EnvConfig, canonical_info_keys, info_signals
from .roads import MixtureProgram

__all__ = ["QuarterCarMRVectorEnv", "parallel_kernel", "PARALLEL_MIN_ENVS", "INFO_SIGNALS"]

_MODES = {
    AutoresetMode.NEXT_STEP: K.AUTORESET_NEXT,
    AutoresetMode.SAME_STEP: K.AUTORESET_SAME,
    AutoresetMode.DISABLED: K.AUTORESET_NONE,
}

#: below this many envs ``parallel=True`` steps with the serial kernel: waking the threads costs
#: more than they save (and far more on a loaded machine); results are identical either way
PARALLEL_MIN_ENVS = 256


def parallel_kernel(variant: int, lean: bool = False, uniform: bool = False, wk: bool = False):
    """The numba-parallel (``prange`` over blocks of envs) step kernel of a damper specialisation."""
    return K.stepper(variant, parallel=True, lean=lean, uniform=uniform, wk=wk)


def _autoreset_mode(mode: Any) -> AutoresetMode:
    try:
        return AutoresetMode(mode)
    except ValueError:
        raise ValueError(f"unknown autoreset_mode {mode!r}; valid: {[m.value for m in AutoresetMode]}") from None


class QuarterCarMRVectorEnv(VectorEnv):
    """``num_envs`` independent QuarterCarMR-v0 envs stepped by one compiled call.

    Args:
        num_envs: number of envs N (>= 1).
        render_mode: None or ``"rgb_array"`` (a frame of env 0).
        max_episode_steps: time limit in control steps, applied by the kernel's own step counter
            (the registration sets none: ``gymnasium.make_vec`` passes one only when given it).
            The episode is truncated at ``min(max_episode_steps, episode_seconds / control_dt)``
            steps, as the single env made by ``gymnasium.make(..., max_episode_steps=n)``
            truncates at the earlier of its TimeLimit and its own ``episode_seconds``. None:
            ``episode_seconds`` alone.
        autoreset_mode: ``AutoresetMode`` (or its string value). NEXT_STEP (default): a finished
            env returns its reset observation, reward 0 and the reset info on its next step (the
            action is ignored). SAME_STEP: it is reset in the same step; ``info["final_obs"]``
            (object array, ``info["_final_obs"]`` the mask) and ``info["final_info"]`` (dict of
            arrays with masks) hold its last observation and info. DISABLED: call
            ``reset(options={"reset_mask": mask})`` for finished envs before stepping them again.
        parallel: step the envs with numba threads (``prange`` over envs; set the thread count
            with ``numba.set_num_threads`` or ``NUMBA_NUM_THREADS``) when ``num_envs >=
            PARALLEL_MIN_ENVS`` (256; smaller batches use the serial kernel). Results are
            bit-identical to ``parallel=False``. Off by default: the threads compete with torch's
            and with other processes (on a busy machine they are slower than serial).
        **kwargs: the single env's arguments (``EnvConfig.from_dict``), e.g. ``damper``, ``road``,
            ``episode_seconds``, ``normalized_action``.

    Seeding: ``reset(seed=s)`` seeds env i with ``seeding.np_random(s + i)``, so env i is the
    single env reset with ``seed=s + i``; a list of N seeds (int or None) seeds each env; with
    ``seed=None`` each env keeps its generator (a fresh, OS-seeded one at the first reset) and
    starts the episode it drew next, as a single env's ``reset()`` does: a run of seeded and
    unseeded resets and autoresets equals the single env's run of the same resets.

    Reset options: ``{"road": spec}`` (scenario name or mapping) sets the current episode's road
    of every env (later episodes draw from the config again); a list/tuple of N specs sets one
    per env (None entries: draw as usual). A road option draws the episode afresh from the env's
    generator (as the single env does), after the pending one, so an unseeded reset with a road
    does not follow the single env's draw order. ``{"reset_mask": bool array (N,)}`` resets only
    those envs (the others keep running; infos are masked accordingly).

    Infos (dicts of arrays with ``_key`` masks, as ``SyncVectorEnv`` builds them): every step the
    signals named in ``info_keys`` (as in the single env: by default the 10 of
    ``config.DEFAULT_INFO_KEYS``, and ``tyre_lift_off`` for a vehicle with tyre lift-off), as
    float64, and ``tyre_lift_off`` as bool (``"all"``: every signal, ``()``: none); ``error``
    (object array of str)
    for envs that terminated; envs that (auto)reset in the step also get ``road_spec`` (and
    ``vehicle``/``damper`` when randomised) as object arrays of dicts — one dict per env, so
    ``reset(options={"road": info["road_spec"][i]})`` replays env i's road (SyncVectorEnv would
    split the dicts into per-key arrays instead).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 100}
    _spec: EnvSpec | None = None

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, max_episode_steps: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, parallel: bool = False,
                 **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}")
        cfg = EnvConfig.from_dict(kwargs)
        steps = cfg.max_episode_steps
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) \
                    or max_episode_steps < 1:
                raise ValueError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
            steps = min(steps, int(max_episode_steps))
        mode = _autoreset_mode(autoreset_mode)
        n = int(num_envs)
        self.config = cfg
        self.num_envs = n
        self.render_mode = render_mode
        self.max_episode_steps = steps
        self.parallel = bool(parallel)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode,
                         "render_fps": int(round(1.0 / cfg.control_dt))}
        self.v_max = cfg.voltage_max
        self.single_action_space, self.single_observation_space = single_spaces(cfg)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.obs_names: tuple[str, ...] = cfg.obs_names
        # the info's signal rows and keys (EnvConfig.info_keys; None: all)
        keys = canonical_info_keys(cfg.info_keys)
        names, self._info_lift = info_signals(keys)
        self._info_rows = [K.SIG[k] for k in names]
        self._info_keys = (*keys, *("_" + k for k in keys))
        self._n_info = len(keys)
        p = len(self._info_rows)
        self._info_prefix = p if self._info_rows == list(range(p)) else 0

        self.batch = Batch(cfg, n, _MODES[mode], max_steps=steps, masks=self._n_info)  # the step info's masks
        self._kernel = self._pick_kernel()
        self._act = self.batch.actions
        self._act_shapes = ((n, 1), (n,))
        # Each env's generator, packed (48 bytes instead of ~1 kB for a Generator object) and
        # positioned before the draw of its pending episode: the state a single env's generator
        # has before its next reset (``_pcg64``'s layout). Draws go through one scratch generator,
        # or through compiled code (``_program``). The reset info of an episode that starts from
        # its pending spec comes from re-drawing it (deterministic), which costs less memory than
        # keeping the pending infos (docs/performance.md).
        self._rng_state = np.zeros((n, 6), dtype=np.uint64)
        self._has_rng = np.zeros(n, dtype=np.bool_)
        self._seeds: list[int | None] = [None] * n
        self._scratch = np.random.Generator(np.random.PCG64(0))
        # the autoresets' draws compiled, for a config that draws its roads from the mixture and
        # randomises nothing (``_redraw_and_refill``); None: the per-env Python loop
        self._program = (MixtureProgram(self.config.road_sampler) if self.config.road is None
                         and not self.config.randomize else None)
        self._needs_reset = np.zeros(n, dtype=np.bool_)  # DISABLED mode only
        self._started = False
        self._renderer = None

    # ------------------------------------------------------------------ configuration
    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The seed each env's generator was last created from (the OS-entropy seed when reset
        without one; None before the first reset)."""
        return tuple(self._seeds)

    @property
    def np_random(self) -> tuple[np.random.Generator | None, ...]:
        """Copies of the per-env generators (None before the first reset), positioned where the
        single env's generator would be: before the draw of the env's next episode."""
        gens = []
        for i in range(self.num_envs):
            if self._has_rng[i]:
                gen = np.random.Generator(np.random.PCG64(0))
                gen.bit_generator.state = self._load(i).bit_generator.state
                gens.append(gen)
            else:
                gens.append(None)
        return tuple(gens)

    def _load(self, i: int) -> np.random.Generator:
        """The scratch generator, set to env i's saved state."""
        return _pcg64.unpack_state(self._rng_state[i].tolist(), self._scratch)

    def _save(self, i: int, gen: np.random.Generator) -> None:
        self._rng_state[i] = _pcg64.pack_state(gen)

    def _draw_pending(self, i: int, gen: np.random.Generator) -> None:
        """Draw env i's pending episode from ``gen`` (saved first: the state before it)."""
        self._save(i, gen)
        self.batch.set_spec(i, draw_episode(self.config, gen)[0], pending=True)

    def set_autoreset_mode(self, mode: AutoresetMode | str) -> None:
        """Switch the autoreset mode (the kernel's ``C[C_AUTORESET]`` and ``metadata``).

        The envs must be reset afterwards: ``step`` raises until ``reset()`` is called.
        """
        mode = _autoreset_mode(mode)
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.batch.C[K.C_AUTORESET] = _MODES[mode]
        self._started = False

    # ------------------------------------------------------------------ reset
    def _seed_list(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(n)]
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"a list of seeds must have length num_envs={n}, got {len(seeds)}")
        for s in seeds:
            if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer))):
                raise ValueError(f"seeds must be integers or None, got {s!r}")
        return [None if s is None else int(s) for s in seeds]

    def _road_list(self, road: Any) -> list[Any]:
        if isinstance(road, (list, tuple)):
            if len(road) != self.num_envs:
                raise ValueError(f"a list of roads must have length num_envs={self.num_envs}, got {len(road)}")
            return list(road)
        return [road] * self.num_envs

    def _reset_rows(self, idx: np.ndarray, seeds: list[int | None], roads: list[Any]) -> list[dict[str, Any]]:
        """Start new episodes in rows ``idx``: (re)seed, draw the current and the pending episode.

        Returns the reset infos (``road_spec``, ...) of the started episodes, aligned with ``idx``.
        """
        cfg, b = self.config, self.batch
        started = []
        for i in idx.tolist():
            s, road = seeds[i], roads[i]
            if s is None and self._has_rng[i]:
                gen = self._load(i)
                if road is None:  # the pending episode is what a single env's reset() draws
                    row, info = draw_episode(cfg, gen)
                else:
                    draw_episode(cfg, gen, row=False)  # skip the pending episode
                    row, info = draw_episode(cfg, gen, road)
            else:
                gen, self._seeds[i] = seeding.np_random(s)
                self._has_rng[i] = True
                row, info = draw_episode(cfg, gen, road)
            b.set_spec(i, row)
            self._draw_pending(i, gen)
            started.append(info)
        b.reset(idx)
        self._needs_reset[idx] = False
        return started

    def reset_envs(self, seed: int | Sequence[int | None] | None,
                   options: dict[str, Any] | None) -> tuple[np.ndarray, np.ndarray | None, list[dict[str, Any]]]:
        """``reset`` without its info, for adapters that build their own (``sb3.SB3VecEnv``): returns
        the envs reset, the reset mask (None: every env) and the new episodes' specs."""
        n = self.num_envs
        seeds = self._seed_list(seed)
        road = None
        mask = None
        if options:
            unknown = set(options) - {"road", "reset_mask"}
            if unknown:
                raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: ['reset_mask', 'road']")
            road = options.get("road")
            mask = options.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (n,):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), "
                                 f"got {mask.dtype} {mask.shape}")
            if not self._started and not mask.all():
                raise RuntimeError("the first reset() must reset every env (no reset_mask)")
            idx = np.flatnonzero(mask)
        else:
            idx = np.arange(n)
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        started = self._reset_rows(idx, seeds, self._road_list(road))
        self._started = True
        return idx, mask, started

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every env (or those of ``options["reset_mask"]``); see the class docstring."""
        idx, mask, started = self.reset_envs(seed, options)
        b = self.batch
        info = self._signal_info(b.sig, mask)
        self._add_episode_infos(info, idx, started)
        return b.obs, info  # new arrays after every reset (Batch.reset)

    # ------------------------------------------------------------------ step
    def _load_actions(self, actions: Any) -> None:
        """``actions`` ((N, 1) or (N,), real numbers) into the kernel's float64 buffer (the kernel
        itself rejects non-finite values, ``advance``)."""
        act = self._act
        if type(actions) is np.ndarray and actions.shape in self._act_shapes:
            if actions.dtype in _FLOATS:
                K.load_actions(actions.reshape(self.num_envs), act)
                return
            if actions.dtype.kind in "iu":
                np.copyto(act, actions.reshape(self.num_envs), casting="unsafe")
                return
        try:
            arr = np.asarray(actions)
            if arr.dtype.kind not in "biuf":
                raise TypeError(f"dtype {arr.dtype} is not a real number type")
            arr = arr.astype(np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"actions must be numeric with shape ({self.num_envs}, 1): {exc}") from None
        if arr.shape not in self._act_shapes:
            raise ValueError(f"actions must have shape ({self.num_envs}, 1) (or ({self.num_envs},)), "
                             f"got {arr.shape}")
        np.copyto(act, arr.reshape(self.num_envs))

    def advance(self, actions: Any, with_info: bool = False) -> tuple[np.ndarray, list[dict[str, Any]], int,
                                                                      dict[str, Any] | None]:
        """``step`` without its result tuple, for adapters (``sb3.SB3VecEnv``): validate, run the compiled step, refill pending specs; returns the rows that reset,
        the reset infos of their new episodes, the number of envs that terminated and, with
        ``with_info``, the step info's signals and masks (``_signal_info``). ValueError naming
        the envs for non-finite actions: the kernel checks them before it writes anything, and
        the batch keeps the arrays of the step before."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        self._load_actions(actions)
        if self.autoreset_mode is AutoresetMode.DISABLED and self._needs_reset.any():
            raise RuntimeError(f"env(s) {np.flatnonzero(self._needs_reset)[:20].tolist()} finished: with "
                               "autoreset DISABLED reset them (options={'reset_mask': ...}) before stepping")
        b = self.batch
        previous = b.renew(sig=bool(self._info_rows))  # the info's signal rows are views of sig
        # the info's arrays are views of the new arrays, which the kernel fills: made before its
        # call, which leaves the interpreter's caches cold (docs/performance.md)
        info = (self._signal_info(b.sig, lift_off=b.flags[K.FLAG_LIFT_OFF], step_masks=b.flags[K.N_FLAG:])
                if with_info else None)
        n_bad, n_reset, n_terminated = self._kernel(b.W, b.C, self._act, b.obs, b.sig, b.out, b.flags, b.final_obs,
                                                    b.final_sig, b.rec)
        if n_bad:
            b.restore(previous)
            raise non_finite_error(self._act)
        if b.preview is not None:
            b.after_step(n_reset)
        if n_reset:
            idx = np.flatnonzero(b.out[K.OUT_RESET])
            if self._program is not None:
                return idx, self._redraw_and_refill(idx), n_terminated, info
            started = []
            for i in idx.tolist():
                gen = self._load(i)
                started.append(draw_episode(self.config, gen, row=False)[1])  # re-draw the consumed pending spec: its info
                self._draw_pending(i, gen)
            return idx, started, n_terminated, info
        return _EMPTY, [], n_terminated, info

    def _redraw_and_refill(self, idx: np.ndarray) -> list[dict[str, Any]]:
        """The autoreset of envs ``idx`` through the compiled draws (``MixtureProgram``; a
        config that draws its roads from the mixture and randomises nothing): the reset infos of
        the consumed pending episodes, re-drawn from the saved generator states, which then
        stand before the next pending episodes; those drawn from copies of them and written in
        one pass. The same values and generator states as the per-env Python loop (tests)."""
        prog = self._program
        consumed, _ = prog.draw(self._rng_state, idx)
        states = self._rng_state[idx]  # a copy: the saved states stay before the pending draws
        drawn, keys = prog.draw(states, np.arange(idx.size))
        self.batch.set_pending_roads(idx, prog.rows(drawn), keys)
        return [{"road_spec": s} for s in prog.specs(consumed)]

    def step(self, actions: Any):
        """Step every env; returns fresh (obs, rewards, terminations, truncations, infos)."""
        idx, started, n_terminated, info = self.advance(actions, with_info=True)
        b = self.batch
        flags = b.flags  # the arrays of a step are new (Batch.renew): no copies
        terminated = flags[K.FLAG_TERMINATED]
        truncated = flags[K.FLAG_TRUNCATED]
        rewards = b.out[K.OUT_REWARD]
        mode = self.autoreset_mode
        if idx.size:
            self._add_episode_infos(info, idx, started)
        if mode is AutoresetMode.SAME_STEP:
            if idx.size:
                done = np.zeros(self.num_envs, dtype=np.bool_)
                done[idx] = True
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in idx.tolist():
                    final_obs[i] = b.final_obs[i].copy()
                final_info = self._signal_info(b.final_sig, done)
                if n_terminated:
                    self._add_errors(final_info, terminated, b.final_sig[K.G_T])
                info["final_obs"] = final_obs
                info["_final_obs"] = done
                info["final_info"] = final_info
                info["_final_info"] = done.copy()
        else:
            if n_terminated:
                self._add_errors(info, terminated, b.sig[K.G_T])
            if mode is AutoresetMode.DISABLED:
                np.logical_or(terminated, truncated, out=self._needs_reset)
        return b.obs, rewards, terminated, truncated, info

    # ------------------------------------------------------------------ infos
    def _signal_info(self, sig: np.ndarray, mask: np.ndarray | None = None, lift_off: np.ndarray | None = None,
                     step_masks: np.ndarray | None = None) -> dict[str, Any]:
        """Every signal as a float64 (N,) array (rows of ``sig``, which must not be written
        again: a step's or reset's new array; a copy when masked), ``tyre_lift_off`` (``lift_off``,
        the step's flag row, or computed from ``sig``), and their masks (the rows of
        ``step_masks``, the step's rows of True, or made here)."""
        n = self.num_envs
        if mask is None:
            vals = sig
            masks = np.ones((self._n_info, n), dtype=np.bool_) if step_masks is None else step_masks
        else:
            vals = sig.copy()
            masks = np.empty((self._n_info, n), dtype=np.bool_)
            masks[:] = mask
            vals[:, ~mask] = 0.0
        p = self._info_prefix  # the rows are the first p signals: views by iteration (faster)
        rows = list(vals[:p]) if p else [vals[r] for r in self._info_rows]
        if self._info_lift:
            if lift_off is None:
                lift_off = vals[K.G_CONTACT] <= 0.0
                if mask is not None:
                    lift_off &= mask
            rows.append(lift_off)
        rows.extend(masks)
        return dict(zip(self._info_keys, rows))

    def _add_errors(self, info: dict[str, Any], terminated: np.ndarray, t: np.ndarray) -> None:
        """``error`` for the envs that terminated, at their times t."""
        err = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(terminated).tolist():
            err[i] = divergence_message(float(t[i]))
        info["error"] = err
        info["_error"] = terminated.copy()

    def _add_episode_infos(self, info: dict[str, Any], idx: np.ndarray, started: list[dict[str, Any]]) -> None:
        """``road_spec`` (and the randomised ``vehicle``/``damper``) of the episodes started in ``idx``."""
        n = self.num_envs
        for i, episode in zip(idx.tolist(), started):
            for key, value in episode.items():
                arr = info.get(key)
                if arr is None:
                    arr = info[key] = np.full(n, None, dtype=object)
                    info["_" + key] = np.zeros(n, dtype=np.bool_)
                arr[i] = value
                info["_" + key][i] = True

    # ------------------------------------------------------------------ render / close
    def render(self):
        """An rgb_array frame of env 0 (None without ``render_mode``)."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from .env import frame_from_signals
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.render(frame_from_signals(self.batch.sig[:, 0], self.v_max, self.config.damper.name))

    @property
    def spec(self) -> EnvSpec | None:
        """The ``EnvSpec`` that ``gym.make_vec`` gave the env, its ``max_episode_steps`` the envs'
        time limit (``max_episode_steps`` above); None for an env made directly."""
        return self._spec

    @spec.setter
    def spec(self, spec: EnvSpec | None) -> None:
        # make_vec copies the registered spec, whose max_episode_steps is None (no TimeLimit)
        self._spec = spec_with_steps(spec, self.max_episode_steps)

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_kernel"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._kernel = self._pick_kernel()

    def use_full_loop(self) -> None:
        """The kernel's full loop from the next step on (``Batch.use_full_loop``)."""
        self.batch.use_full_loop()
        self._kernel = self._pick_kernel()

    def _pick_kernel(self):
        return self.batch.stepper(self.parallel and self.num_envs >= PARALLEL_MIN_ENVS)

    def __repr__(self) -> str:
        return f"QuarterCarMRVectorEnv(num_envs={self.num_envs}, autoreset_mode={self.autoreset_mode.value})"


_EMPTY = np.zeros(0, dtype=np.int64)
#: action dtypes copied by the compiled ``kernel.load_actions`` (others through numpy)
_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
