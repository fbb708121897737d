"""QuarterCarMR-v0: the single Gymnasium environment."""

from __future__ import annotations

from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np

from . import kernel as K
from .batch import SingleBatch, draw_episode, single_spaces
from .config import EnvConfig, canonical_info_keys

_SIGNALS = K.SIGNALS
# positions of the outputs in SingleBatch.sig_out (the signals, then the outputs)
_REWARD, _TERMINATED, _TRUNCATED = (K.N_SIG + K.OUT_REWARD, K.N_SIG + K.OUT_TERMINATED, K.N_SIG + K.OUT_TRUNCATED)
_ERROR = ("non-finite state at t = {t:.4f} s: the integration diverged (the state was kept at its last "
          "finite value); reduce sim_dt or check the parameters")


def _info_function(names: tuple[str, ...], lift: bool) -> Callable[[Sequence[float]], dict[str, Any]]:
    """The function ``sig -> {name: sig[SIG[name]] for name in names}`` (and ``tyre_lift_off``
    with ``lift``) of a kernel signal row (a list that starts with the N_SIG signals), written
    out as one dict display: with its keys constants CPython builds it a fifth faster than
    ``dict(zip(...))`` for the 23 keys of the full info (docs/performance.md). The names are
    signal names (``kernel.SIG``), so the generated source holds only their reprs and indexes."""
    items = [f"{name!r}: sig[{K.SIG[name]:d}]" for name in names]
    if lift:
        items.append(f"'tyre_lift_off': sig[{K.G_CONTACT:d}] <= 0.0")
    namespace: dict[str, Any] = {}
    exec(f"def info(sig):\n    return {{{', '.join(items)}}}\n", namespace)
    return namespace["info"]


#: the per-step info dict from a kernel signal row: every signal and ``tyre_lift_off``
info_from_signals = _info_function(_SIGNALS, True)
info_from_signals.__module__, info_from_signals.__name__, info_from_signals.__qualname__ = (
    __name__, "info_from_signals", "info_from_signals")  # picklable by reference


def _no_info(sig: Sequence[float]) -> dict[str, Any]:
    return {}


def info_builder(keys: tuple[str, ...] | None) -> Callable[[Sequence[float]], dict[str, Any]]:
    """``info_from_signals`` restricted to ``keys`` (``EnvConfig.info_keys``; None: all): the
    named signals in kernel order, then ``tyre_lift_off`` if named. (Picklable only for None
    and no keys: an env makes it again on unpickling.)"""
    if keys is None:
        return info_from_signals
    keys = canonical_info_keys(keys)
    names = tuple(k for k in keys if k in K.SIG)
    lift = "tyre_lift_off" in keys
    if not names and not lift:
        return _no_info
    return _info_function(names, lift)


_FLOAT_DTYPES = frozenset(np.dtype(t) for t in (np.float16, np.float32, np.float64))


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

    ## Rewards

    ``r = -(w_z (z_s/z_ref)^2 + w_a (z_s''/a_ref)^2) - w_travel ((|z_s - z_u| - travel_limit)^+ /
    travel_limit)^2 - w_voltage (v/v_max)^2``, the squares averaged over the control step's
    sub-steps. Defaults w_z = w_a = 1, z_ref = 0.02 m, a_ref = 1 m/s^2, w_travel = w_voltage = 0.

    ## Starting State

    At rest in static equilibrium on the road height r(0); damper states and voltage zero. With no
    ``road`` given, each reset draws a road from ``road_mixture`` through ``np_random``.

    ## Episode End

    - Termination: only on physical failure (a diverging integration: a non-finite state or
      acceleration, or |z_s| + |z_u| beyond 1e4 m); ``info["error"]`` says why, and the
      observation and reward are those of the last finite state.
    - Truncation: after ``episode_seconds`` (default 10 s = 1000 steps), also applied by the
      registered TimeLimit (``max_episode_steps``).

    ## Arguments

    | argument            | default        | meaning                                                 |
    |---------------------|----------------|---------------------------------------------------------|
    | `vehicle`           | `"eshkabilov"` | preset name (`eshkabilov`, `passenger`), VehicleParams or mapping |
    | `damper`            | `"bouc_wen"`   | `passive`, `bingham`, `dahl`, `lugre`, `bouc_wen`, `spencer`, params or mapping |
    | `damper_input`      | `"relative"`   | `relative` (z_s - z_u, physical) or `sprung` (the paper's wiring) |
    | `road`              | None           | scenario name or road spec; None draws from the mixture |
    | `road_mixture`      | default.yaml   | per-episode road distribution                           |
    | `v_max`             | None           | None: the damper's rated maximum, 5.0 V (the paper's) for its four models, 2.25 V for spencer |
    | `voltage_lag`       | None           | current-driver rate η [1/s] of u' = -η(u - v)           |
    | `control_dt`        | 0.01 s         | action period                                           |
    | `sim_dt`            | 0.001 s        | RK4 step (control_dt must be a multiple)                |
    | `episode_seconds`   | 10 s           | time limit (truncation)                                 |
    | `normalized_action` | False          | action in [-1, 1] instead of volts                      |
    | `observation`       | 8 signals      | names from the table above                              |
    | `obs_noise`         | {}             | signal -> Gaussian noise std                            |
    | `reward`            | see Rewards    | RewardWeights or mapping                                |
    | `randomize`         | {}             | per-episode parameter scale factors                     |
    | `info_keys`         | see Info       | the signals in the info: the names to report, `"all"`, or `()` for none (see Info) |
    | `config`            | None           | YAML file (or name in configs/env/) of these arguments  |
    | `render_mode`       | None           | `rgb_array` or `human`                                  |

    ## Info

    Every step and reset reports the signals that ``info_keys`` names, in the order of
    ``config.INFO_SIGNALS`` (SI units); by default all of them but the three energy integrals
    ``e_road, e_visc, e_mr`` (``config.DEFAULT_INFO_KEYS``). A reset adds ``road_spec`` (replay it
    with ``reset(options={"road": info["road_spec"]})``); ``error`` and the randomised ``vehicle``
    and ``damper`` are always reported.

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
    | `tyre_lift_off` | bool | the contact force has reached zero (with ``tyre_lift_off``) |

    ``info_keys="all"`` (or None) reports every key, ``()`` none (an empty step info, the fastest
    steps: the 20 default keys are ~30 % of a step through ``gym.make``). The energy integrals run in the
    kernel only for an env that reports one of them (``batch.lean``); ``qcar_env.simulate``
    records them all.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = EnvConfig.from_dict(kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.config.control_dt))}
        cfg = self.config
        self.v_max = cfg.voltage_max
        self.action_space, self.observation_space = single_spaces(cfg)
        self.obs_names: tuple[str, ...] = cfg.observation
        self._batch = SingleBatch(cfg)
        self._info = info_builder(cfg.info_keys)
        self._lean = self._info is _no_info
        self._renderer = None
        self._started = False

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
        self._started = True
        info.update(self._info(b.sig_out_list()))
        return b.obs0.copy(), info

    def step(self, action: Any):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        # the common case first: a float array of shape (1,) (item() gives a Python float; ndim
        # and the size check of item() cost less than comparing the shape tuple)
        if action.__class__ is np.ndarray and action.dtype in _FLOAT_DTYPES and action.ndim == 1 \
                and action.size == 1:
            a = action.item()
        else:
            a = _action_value(action)
        if a - a != 0.0:  # inf or nan
            raise ValueError(f"action must be finite, got {a!r}")
        b = self._batch
        b.step1(b.F, b.obs, a)
        if self._lean:  # no signal in the info: only the outputs are read
            v = b.outs_list()
            terminated = v[K.OUT_TERMINATED] != 0.0
            info = {"error": _ERROR.format(t=b.sig_out[K.G_T])} if terminated else {}
            return b.obs0.copy(), v[K.OUT_REWARD], terminated, v[K.OUT_TRUNCATED] != 0.0, info
        v = b.sig_out_list()  # the signals, then the outputs
        info = self._info(v)
        terminated = v[_TERMINATED] != 0.0
        if terminated:
            info["error"] = _ERROR.format(t=v[K.G_T])
        return b.obs0.copy(), v[_REWARD], terminated, v[_TRUNCATED] != 0.0, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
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
        del state["_info"]  # a generated function: made again from the config
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._info = info_builder(self.config.info_keys)
