"""QuarterCarMR-v0: the single Gymnasium environment."""

from __future__ import annotations

from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.error import ResetNeeded

from . import kernel as K
from .batch import SingleBatch, divergence_message, draw_episode, single_spaces, spec_with_steps
from .config import LIFT_OFF, EnvConfig, info_signals

_SIGNALS = K.SIGNALS
_REWARD, _TRUNCATED = 0, 2  # positions in SingleBatch.values' tuple (terminated at 1)


def _info_function(names: tuple[str, ...], lift: bool, time_limit: bool = False, offset: int = 0,
                   rows: Sequence[int] | None = None) -> Callable[..., dict[str, Any]]:
    """The function ``sig -> {name: the signal's value}`` (and ``tyre_lift_off`` with ``lift``:
    the contact force <= 0) of a sequence ``sig`` that holds, from position ``offset`` on, the
    signal rows ``rows`` (``kernel.SIG``) in order; None: every signal, so a row of ``sig`` at
    offset 0.
    It is written out as one dict display: with its keys constants CPython builds it a fifth
    faster than ``dict(zip(...))`` for the 23 keys of the full info (docs/performance.md). With
    ``time_limit`` it takes a second argument, the value of ``"TimeLimit.truncated"`` (SB3's
    key, for ``sb3.SB3VecEnv``). The names are signal names (``kernel.SIG``), so the generated
    source holds only their reprs and indexes."""
    items = _info_items(names, lift, offset, rows, "sig")
    if time_limit:
        items.append("'TimeLimit.truncated': tl")
    namespace: dict[str, Any] = {}
    exec(f"def info(sig{', tl' if time_limit else ''}):\n    return {{{', '.join(items)}}}\n", namespace)
    return namespace["info"]


def _info_items(names: tuple[str, ...], lift: bool, offset: int, rows: Sequence[int] | None, var: str) -> list[str]:
    """The items of an info's dict display (``_info_function``) that read the signals from the
    sequence named ``var``."""
    at = {r: offset + m for m, r in enumerate(range(K.N_SIG) if rows is None else rows)}
    items = [f"{name!r}: {var}[{at[K.SIG[name]]:d}]" for name in names]
    if lift:
        items.append(f"{LIFT_OFF!r}: {var}[{at[K.G_CONTACT]:d}] <= 0.0")
    return items


#: the per-step info dict from a kernel signal row: every signal and ``tyre_lift_off``
info_from_signals = _info_function(_SIGNALS, True)
info_from_signals.__module__, info_from_signals.__name__, info_from_signals.__qualname__ = (
    __name__, "info_from_signals", "info_from_signals")  # picklable by reference


def _no_info(sig: Sequence[float]) -> dict[str, Any]:
    return {}


def info_builder(keys: tuple[str, ...] | None, offset: int = 0,
                 rows: Sequence[int] | None = None) -> Callable[[Sequence[float]], dict[str, Any]]:
    """``info_from_signals`` restricted to ``keys`` (``EnvConfig.info_keys``; None: all): the
    named signals in kernel order, then ``tyre_lift_off`` if named, of a sequence with the
    signal rows ``rows`` (None: all) from position ``offset`` on (``_info_function``).
    (Picklable only for every key of a signal row and for no keys: an env makes it again on
    unpickling.)"""
    if keys is None and offset == 0 and rows is None:
        return info_from_signals
    names, lift = info_signals(keys)
    if not names and not lift:
        return _no_info
    return _info_function(names, lift, offset=offset, rows=rows)


def step_tail(keys: tuple[str, ...] | None, values: Callable[[], Sequence[float]],
              obs_copy: Callable[[], np.ndarray]) -> Callable[[], tuple | None]:
    """The single env's step result after its kernel call: ``f() -> (obs, reward, False,
    truncated, info)`` from one reading ``values()`` of the workspace
    (``SingleBatch.values(info_rows(keys))``), or None if the step terminated (the env adds the
    error to that result). One generated function, so that the common step makes one call
    after the kernel's; the info's dict display as ``info_builder``'s."""
    items = _info_items(*info_signals(keys), 3, info_rows(keys), "v")
    namespace: dict[str, Any] = {"values": values, "obs_copy": obs_copy}
    exec("def tail():\n    v = values()\n    if v[1] != 0.0:\n        return None\n"
         f"    return obs_copy(), v[0], False, v[2] != 0.0, {{{', '.join(items)}}}\n", namespace)
    return namespace["tail"]


def info_rows(keys: tuple[str, ...] | None) -> list[int]:
    """The signal rows (``kernel.SIG``) that the info of ``keys`` reads, each once, in increasing
    order: the rows that the single env reads after a step (``SingleBatch.values``)."""
    return sorted(set(packed_rows(keys)))


def packed_rows(keys: Sequence[str] | str | None) -> list[int]:
    """The signal rows (``kernel.SIG``) that the step info of ``keys`` reads, in the order of a
    row that ``step_info_builder``'s function takes: the named signals (``config.info_signals``),
    then the contact force if ``tyre_lift_off`` is named."""
    names, lift = info_signals(keys)
    return [K.SIG[k] for k in names] + ([K.G_CONTACT] if lift else [])


def step_info_builder(keys: Sequence[str] | str | None) -> Callable[[Sequence[float], bool], dict[str, Any]]:
    """``(row, tl) -> info``: the step info of ``keys`` (``config.info_signals``) from a packed
    row of the signals it reads (``packed_rows``), with ``"TimeLimit.truncated": tl``
    (``sb3.SB3VecEnv``)."""
    return _info_function(*info_signals(keys), time_limit=True, rows=packed_rows(keys))


_NDARRAY = np.ndarray
_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)


def _action_value(action: Any) -> float:
    """The action as a Python float: a real number or a real array of shape (1,) (ValueError
    otherwise)."""
    arr = np.asarray(action)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"action must be a real number or array of shape (1,), got {action!r}")
    if arr.shape not in ((1,), ()):
        raise ValueError(f"action must have shape (1,), got {arr.shape}")
    return float(arr.reshape(-1)[0])


def frame_from_signals(sig, v_max: float, damper: str):
    """The render Frame of a kernel signal row."""
    from .render import Frame

    return Frame(t=float(sig[K.G_T]), z_s=float(sig[K.G_ZS]), z_u=float(sig[K.G_ZU]), road=float(sig[K.G_ROAD]),
                 voltage=float(sig[K.G_VOLT]), v_max=v_max, force=float(sig[K.G_FORCE]), damper=damper)


class QuarterCarMREnv(gym.Env):
    """Quarter-car suspension with a magneto-rheological damper (Eshkabilov, paper eqs. (1)-(11)).

    A 2-DOF quarter car (sprung mass m_s on suspension k_s, c_s and an MR damper; unsprung mass
    m_u on the tyre k_u, c_u) is driven by a road r(t). The action is the damper's control
    voltage, held over each control step; the physics is integrated by RK4 at ``sim_dt``.
    Gravity is balanced in static equilibrium: all displacements are about it.

    ## Action Space

    ``Box(0, v_max, (1,), float32)``: the commanded damper voltage [V]. With
    ``normalized_action=True`` it is ``Box(-1, 1, (1,), float32)`` mapped linearly to [0, v_max].
    Values outside the box are clipped; NaN, inf or a wrong shape raise ValueError.

    ## Observation Space

    ``Box(low, high, (n,), float32)`` of the signals named in ``observation`` (default the first
    eight below), with optional Gaussian sensor noise (``obs_noise``) and clipped to the bounds:

    | name             | unit   | bounds        | meaning                                        |
    |------------------|--------|---------------|------------------------------------------------|
    | `z_s`            | m      | ±5            | body displacement about static equilibrium     |
    | `dz_s`           | m/s    | ±50           | body velocity                                  |
    | `z_u`            | m      | ±5            | wheel displacement                             |
    | `dz_u`           | m/s    | ±50           | wheel velocity                                 |
    | `ddz_s`          | m/s^2  | ±5000         | body acceleration                              |
    | `travel`         | m      | ±5            | suspension travel z_s - z_u                    |
    | `dtravel`        | m/s    | ±50           | travel rate                                    |
    | `voltage`        | V      | [0, v_max]    | applied voltage (after the optional lag)       |
    | `ddz_u`          | m/s^2  | ±5e4          | wheel acceleration                             |
    | `road`, `droad`  | m, m/s | ±5, ±50       | road height and vertical velocity              |
    | `force`          | N      | ±1e6          | MR damper force (load cell)                    |
    | `tyre_force`     | N      | ±1e7          | dynamic tyre force                             |
    | `contact_force`  | N      | ±1e7          | total tyre contact force                       |
    | `damper_state_0/1` | model | ±1e3         | internal damper states                         |
    | `a_w`            | m/s^2  | ±5000         | ISO 2631-1 W_k-weighted body acceleration      |
    | `road_ahead_<τ>` | m      | ±5            | road preview: r(t + τ) for each τ of `preview`, after the signals |

    With ``preview`` (look-ahead times τ [s], whole numbers of control steps) the observation
    ends with the road height τ ahead of the tyre, exact (a road is a pure function of its spec,
    seed and t; ``qcar_env.preview``) or with Gaussian noise of sd ``preview_noise`` [m].

    ## Rewards

    ``r = -(w_z (z_s/z_ref)^2 + w_a (z_s''/a_ref)^2 + w_aw (a_w/a_ref)^2 + w_tyre (ρ/tyre_ref)^2)
    - w_travel ((|z_s - z_u| - travel_limit)^+ / travel_limit)^2 - w_voltage (v/v_max)^2``, the
    squares averaged over the control step's sub-steps; a_w is the W_k-weighted body acceleration
    (ISO 2631-1:1997, Annex A, filtered in the kernel at the sub-step rate, exactly as
    ``metrics.wk_filter`` filters a record sampled every ``sim_dt``) and ρ = F_t / ((m_s + m_u) g)
    the dynamic tyre load ratio. Defaults w_z = w_a = 1, z_ref = 0.02 m, a_ref = 1 m/s^2,
    w_travel = w_voltage = w_aw = w_tyre = 0, tyre_ref = 0.1. ``QuarterCarMRAuto-v0``
    (``configs/env/auto.yaml``) rewards comfort as the benchmark measures it: w_aw = 1 with tyre-load
    and travel terms, so that the return is -(n_steps) (a_w,rms^2 + ...) over an episode.

    ## Registered settings

    | id | config | setting |
    |----|--------|---------|
    | `QuarterCarMR-v0` | (defaults) | the paper's quarter car (Table 1), Bouc-Wen damper 0-5 V, the default road mixture |
    | `QuarterCarMRSpencer-v0` | `spencer` | passenger corner (`passenger`: 400/50 kg, 20/250 kN/m, lift-off, ±80 mm end stops), Spencer damper 0-2.25 V, η = 190 1/s |
    | `QuarterCarMRAuto-v0` | `auto` | passenger corner, `auto_mr` damper 0-5 V, η = 66.7 1/s (15 ms), ISO B-D at 10-30 m/s and obstacles; reward w_aw = 1, w_tyre = 0.25 (tyre_ref 0.25), w_travel = 1 (limit 0.07 m), w_z = w_a = 0; observation adds `force`, info the W_k signals and `tyre_lift_off` |
    | `QuarterCarMRAutoPreview-v0` | `auto_preview` | `QuarterCarMRAuto-v0` with a road preview of 10 points, 0.05-0.5 s ahead (observation of 19 values) |

    ## Starting State

    At rest in static equilibrium on the road height r(0); damper states and voltage zero. With no
    ``road`` given, each reset draws a road from ``road_mixture`` through ``np_random``.

    ## Episode End

    - Termination: only on physical failure (a diverging integration: a non-finite state or
      acceleration, or |z_s| + |z_u| beyond 1e4 m); ``info["error"]`` says why, and the
      observation and reward are those of the last finite state.
    - Truncation: after ``episode_seconds`` (default 10 s = 1000 steps), by the env's own step
      counter, which ``env.spec.max_episode_steps`` states (for any ``episode_seconds`` and
      ``control_dt``). ``gym.make`` adds no wrapper (the registration sets no
      ``max_episode_steps``, ``order_enforce=False`` and ``disable_env_checker=True``; the env's
      ``spec`` setter writes the limit into the spec that ``gym.make`` gives it): the env raises
      ``gymnasium.error.ResetNeeded`` for a step or render before the first reset, as
      OrderEnforcing would; ``gym.make(id, max_episode_steps=n)`` adds a TimeLimit of n steps
      (and ``gym.make(env.spec)`` one of the env's own length) and ``disable_env_checker=False``
      the PassiveEnvChecker.

    ## Arguments

    | argument            | default        | meaning                                                 |
    |---------------------|----------------|---------------------------------------------------------|
    | `vehicle`           | `"eshkabilov"` | preset name (`eshkabilov`, `passenger`), VehicleParams or mapping |
    | `damper`            | `"bouc_wen"`   | `passive`, `bingham`, `dahl`, `lugre`, `bouc_wen`, `spencer`, `variable`, a preset (`auto_mr`), params or mapping |
    | `damper_input`      | `"relative"`   | `relative` (z_s - z_u, physical) or `sprung` (the paper's wiring) |
    | `road`              | None           | scenario name or road spec; None draws from the mixture |
    | `road_mixture`      | default.yaml   | per-episode road distribution                           |
    | `v_max`             | None           | None: the damper's rated maximum, 5.0 V (the paper's) for its four models, `variable` and `auto_mr`, 2.25 V for spencer |
    | `voltage_lag`       | None           | current-driver rate η [1/s] of u' = -η(u - v)           |
    | `control_dt`        | 0.01 s         | action period                                           |
    | `sim_dt`            | 0.001 s        | RK4 step (control_dt must be a multiple)                |
    | `episode_seconds`   | 10 s           | time limit (truncation)                                 |
    | `normalized_action` | False          | action in [-1, 1] instead of volts                      |
    | `observation`       | 8 signals      | names from the table above                              |
    | `obs_noise`         | {}             | signal -> Gaussian noise std                            |
    | `reward`            | see Rewards    | RewardWeights or mapping                                |
    | `randomize`         | {}             | per-episode scale factors, `{vehicle/damper: {parameter: factor}}`; a factor is a constant, `{uniform: [lo, hi]}`, `{log_uniform: [lo, hi]}` or `{choice: [...]}` |
    | `info_keys`         | `"default"`    | the signals in the info: the names to report, `"default"`, `"all"`, or `()` for none (see Info) |
    | `preview`           | ()             | road preview look-ahead times [s] (whole control steps, increasing, <= 10 s) |
    | `preview_noise`     | 0.0            | Gaussian noise sd of every preview value [m]            |
    | `config`            | None           | YAML file (or name in configs/env/) of these arguments  |
    | `render_mode`       | None           | `rgb_array` or `human`                                  |

    A bad value raises ValueError naming its path (``vehicle.m_s``, ``damper.c0``, ``reward.w_a``,
    ``randomize.vehicle.m_s``; ``checks``): the wrong type, a non-finite value, one out of its
    range (a mass or stiffness <= 0, a damping < 0, ...) or an unknown key (listing the valid
    ones). A randomisation is checked over its whole range: every factor it can draw (each end
    of a range, each choice; all its forms are bounded) must give a valid parameter.

    ## Info

    Every step and reset reports the signals that ``info_keys`` names, in the order of
    ``config.INFO_SIGNALS`` (SI units); by default (``"default"``) ``z_s, dz_s, z_u, dz_u, ddz_s,
    voltage, road, force, tyre_force, t`` (``config.DEFAULT_INFO_KEYS``: with z_s - z_u, the
    travel, the three classic criteria of ride comfort, working space and road holding), and
    ``tyre_lift_off`` for a vehicle with tyre lift-off (``passenger``). A reset adds
    ``road_spec`` (replay it with ``reset(options={"road": info["road_spec"]})``); ``error`` and
    the randomised ``vehicle`` and ``damper`` are always reported.

    | key | unit | meaning |
    |-----|------|---------|
    | `t` | s | time at the end of the step |
    | `z_s`, `z_u`, `dz_s`, `dz_u`, `ddz_s`, `ddz_u` | m, m/s, m/s^2 | body and wheel motion |
    | `travel`, `dtravel` | m, m/s | suspension travel z_s - z_u and its rate |
    | `road`, `droad` | m, m/s | road height and vertical velocity |
    | `force`, `tyre_force`, `contact_force` | N | MR damper, dynamic tyre and total contact forces |
    | `voltage`, `voltage_cmd` | V | applied and commanded voltage |
    | `damper_state_0/1` | model | internal damper states |
    | `e_road`, `e_visc`, `e_mr` | J | energy from the road, dissipated viscously, by the MR damper |
    | `e_stored` | J | kinetic and spring energy about static equilibrium |
    | `a_w` | m/s^2 | W_k-weighted body acceleration at the end of the step |
    | `a_w_rms`, `tyre_load_rms` | m/s^2, 1 | r.m.s. of a_w and of ρ over the episode so far (every sample at ``sim_dt`` from t = 0: the benchmark's measures) |
    | `tyre_lift_off` | bool | the contact force has reached zero (a default key of a vehicle with ``tyre_lift_off``) |

    ``info_keys="all"`` (or None) reports every key, ``()`` none (an empty step info, the fastest
    steps: each key is a dict entry per step; docs/performance.md). The energy
    integrals run in the kernel only for an env that reports one of them (``batch.lean``);
    ``qcar_env.simulate`` records them all. The W_k filter runs only for an env whose reward
    weighs a_w or the tyre load, or whose observation or ``info_keys`` names a W_k signal
    (``EnvConfig.weighted``; ``"all"`` alone does not): its signals are 0 otherwise.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}
    _spec: EnvSpec | None = None

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = EnvConfig.from_dict(kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.config.control_dt))}
        cfg = self.config
        self.v_max = cfg.voltage_max
        self.action_space, self.observation_space = single_spaces(cfg)
        self.obs_names: tuple[str, ...] = cfg.obs_names
        self._batch = SingleBatch(cfg)
        self._renderer = None
        self._bind()

    @property
    def spec(self) -> EnvSpec | None:
        """The ``EnvSpec`` that ``gym.make`` gave the env, its ``max_episode_steps`` the env's own
        time limit (``episode_seconds / control_dt`` steps); None for an env made directly."""
        return self._spec

    @spec.setter
    def spec(self, spec: EnvSpec | None) -> None:
        # gym.make sets a spec without a time limit (a registered one would add a TimeLimit)
        self._spec = spec_with_steps(spec, self.config.max_episode_steps)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        road = None
        if options:
            unknown = set(options) - {"road"}
            if unknown:
                raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: ['road']")
            road = options.get("road")
        row, info = draw_episode(self.config, self.np_random, road)
        b = self._batch
        b.set_spec(0, row)
        b.reset()
        self._fast = self._path
        info.update(self._info(self._values()))
        return b.obs_copy(), info

    def step(self, action: Any):
        fast = self._fast
        if fast is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        step1, F, tail = fast
        # the common case first: a float32/float64 array of shape (1,) (the dtype by identity,
        # item() for a Python float; ndim and the size check of item() cost less than comparing
        # the shape tuple)
        if action.__class__ is _NDARRAY and ((dt := action.dtype) is _F32 or dt is _F64) and action.ndim == 1 \
                and action.size == 1:
            a = action.item()
        else:
            a = _action_value(action)
        if a - a != 0.0:  # inf or nan
            raise ValueError(f"action must be finite, got {a!r}")
        step1(F, a)
        result = tail()
        if result is None:  # terminated: the state diverged
            v = self._values()  # reward, terminated, truncated, then the signals that the info reads
            info = self._info(v)
            info["error"] = divergence_message(float(self._batch.sig[K.G_T, 0]))
            return self._batch.obs_copy(), v[_REWARD], True, v[_TRUNCATED] != 0.0, info
        return result

    def _bind(self) -> None:
        """The reader of the reward, the flags and the info's signals (``SingleBatch.values``),
        the info function of its tuple and the step's fast path ``_path``, in one tuple (one
        attribute read per step instead of one per object): the compiled step, its workspace
        and the step's result (``step_tail``). ``_fast`` is the path once the env has been
        reset, None before."""
        b = self._batch
        keys = self.config.info_keys
        rows = info_rows(keys)
        self._values = b.values(rows)
        self._info = info_builder(keys, offset=3, rows=rows)  # of the values' tuple
        self._path = (b.step1, b.F, step_tail(keys, self._values, b.obs0.copy if b.preview is None else b.obs_copy))
        self._fast: tuple | None = None

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._fast is None:
            raise ResetNeeded("Cannot call env.render() before calling env.reset()")
        from .render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.render(frame_from_signals(self._batch.sig[:, 0], self.v_max, self.config.damper.name))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # pickling: the batch arrays and config travel; the renderer does not
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        del state["_info"], state["_values"], state["_path"]  # generated functions and bound methods: made again
        state["_fast"] = state["_fast"] is not None  # whether reset was called
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        started = state.pop("_fast")
        self.__dict__.update(state)
        self._bind()
        if started:
            self._fast = self._path
