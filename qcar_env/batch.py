"""A batch of quarter cars in the kernel's layout: the one object the single env, the vector
env and the simulation API drive.

It packs configuration and per-episode specs into the kernel's arrays, draws episodes through
a caller's seeded generator, and calls the compiled step once per control step for the batch.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import asdict, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from . import _rng, kernel as K, roads
from .config import ENERGY_SIGNALS, OBSERVABLE, EnvConfig
from .dampers import DamperParams
from .dampers.core import variant as damper_variant
from .dampers.registry import model_of as damper_model_of
from .roads.registry import check_row as check_road_row
from .params import VehicleParams
from .preview import PREVIEW_BOUND, Preview
from .roads.mixture import draw_value

__all__ = ["Batch", "SingleBatch", "draw_episode", "seeded_episode", "non_finite_error", "divergence_message",
           "plant_row", "config_vector", "lean", "uniform", "spec_with_steps"]


def plant_row(vehicle: VehicleParams, cfg: EnvConfig) -> np.ndarray:
    """The kernel's plant block: vehicle parameters and the core options. The parallel
    suspension damping is ``c_s``, or ``c_s_semi_active`` when an MR damper is fitted and the
    vehicle sets it."""
    return _plant_row(vehicle, cfg.damper.name, cfg.damper_input, cfg.voltage_lag).copy()


@functools.lru_cache(maxsize=256)
def _plant_row(vehicle: VehicleParams, damper: str, damper_input: str, voltage_lag: float | None) -> np.ndarray:
    """``plant_row``, cached (read-only): an episode without vehicle randomisation reuses it."""
    row = np.zeros(K.N_PLANT)
    row[K.P_MS], row[K.P_MU], row[K.P_KS], row[K.P_KU] = vehicle.m_s, vehicle.m_u, vehicle.k_s, vehicle.k_u
    c_s = vehicle.c_s
    if damper != "passive" and vehicle.c_s_semi_active is not None:
        c_s = vehicle.c_s_semi_active
    row[K.P_CS], row[K.P_CU], row[K.P_G] = c_s, vehicle.c_u, vehicle.g
    row[K.P_LIFTOFF] = 1.0 if vehicle.tyre_lift_off else 0.0
    row[K.P_STOP] = vehicle.bump_stop_travel
    row[K.P_KSTOP] = vehicle.bump_stop_stiffness
    row[K.P_WIRING] = K.WIRING_SPRUNG if damper_input == "sprung" else K.WIRING_RELATIVE
    row[K.P_ETA] = 0.0 if voltage_lag is None else voltage_lag
    row[K.P_IMS], row[K.P_IMU] = 1.0 / vehicle.m_s, 1.0 / vehicle.m_u
    row.setflags(write=False)
    return row


def damper_row(damper: DamperParams) -> np.ndarray:
    """The kernel's damper block: the model's packed parameters, zero-padded."""
    return _damper_row(damper).copy()


@functools.lru_cache(maxsize=256)
def _damper_row(damper: DamperParams) -> np.ndarray:
    row = np.zeros(K.N_DAMPER)
    p = damper.pack()
    row[:p.size] = p
    row.setflags(write=False)
    return row


def reports_energy(cfg: EnvConfig) -> bool:
    """Whether the envs of ``cfg`` report an integrated energy signal (in their info)."""
    return cfg.info_keys is None or any(k in ENERGY_SIGNALS for k in cfg.info_keys)


def plain_plant(cfg: EnvConfig) -> bool:
    """Whether the plant of ``cfg`` has none of the core options that the kernel's lean loop
    leaves out: the sprung wiring, end stops and tyre lift-off (``kernel.plant_rhs_of``).
    Vehicle randomisation scales numbers only, so an infinite end-stop travel stays infinite."""
    v = cfg.vehicle
    return cfg.damper_input == "relative" and not v.tyre_lift_off and v.bump_stop_travel == np.inf


def lean(cfg: EnvConfig, energies: bool | None = None) -> bool:
    """Whether a batch of ``cfg`` runs the kernel's lean loop (``kernel.stepper(..., lean)``): a
    plain plant and no energy integrals (``energies``: whether they are needed; None:
    ``reports_energy``). It gives the same values of every other signal, bit for bit; the
    energy integrals stay 0."""
    return plain_plant(cfg) and not (reports_energy(cfg) if energies is None else energies)


def uniform(cfg: EnvConfig) -> bool:
    """Whether every env and episode of ``cfg`` has the same plant and damper parameters (no
    vehicle or damper randomisation): the kernel's integrator then reads them once per block
    instead of per env (``kernel.stepper(..., uniform)``; the same values bit for bit)."""
    return not (cfg.randomize.get("vehicle") or cfg.randomize.get("damper"))


def config_vector(cfg: EnvConfig, autoreset: int, max_steps: int | None = None) -> np.ndarray:
    """The kernel's shared config vector."""
    c = np.zeros(K.C_WIDTH)
    c[K.C_NSUB] = cfg.n_substeps
    c[K.C_H] = cfg.sim_dt
    c[K.C_MAXSTEPS] = cfg.max_episode_steps if max_steps is None else max_steps
    c[K.C_VMAX] = cfg.voltage_max
    c[K.C_NORMACT] = 1.0 if cfg.normalized_action else 0.0
    rw = cfg.reward
    c[K.C_WZ], c[K.C_ZREF], c[K.C_WA], c[K.C_AREF] = rw.w_z, rw.z_ref, rw.w_a, rw.a_ref
    c[K.C_WTRAVEL], c[K.C_TRAVEL_LIM], c[K.C_WVOLT] = rw.w_travel, rw.travel_limit, rw.w_voltage
    if cfg.weighted:
        from .metrics import wk_sos

        c[K.C_WK] = 1.0
        sos = wk_sos(1.0 / cfg.sim_dt)
        for q in range(K.N_WK_SECTIONS):  # b0, b1, b2, a1, a2 (a0 = 1)
            c[K.C_WK_SOS + 5 * q:K.C_WK_SOS + 5 * q + 5] = sos[q, [0, 1, 2, 4, 5]]
    c[K.C_WAW], c[K.C_WTYRE], c[K.C_TYRE_REF] = rw.w_aw, rw.w_tyre, rw.tyre_ref
    c[K.C_AUTORESET] = autoreset
    c[K.C_NOBS] = len(cfg.observation)
    for j, name in enumerate(cfg.observation):
        _, lo, hi, _ = OBSERVABLE[name]
        if name == "voltage":
            hi = cfg.voltage_max
        c[K.C_OBS + j] = K.SIG[name]
        c[K.C_OBS + K.K_MAX + j] = float(cfg.obs_noise.get(name, 0.0))
        c[K.C_OBS + 2 * K.K_MAX + j] = lo
        c[K.C_OBS + 3 * K.K_MAX + j] = hi
    return c


def obs_bounds(cfg: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """The observation's bounds: its signals', then ±PREVIEW_BOUND of each preview point."""
    c = config_vector(cfg, 0)
    n = len(cfg.observation)
    m = len(cfg.preview)
    lo = np.concatenate((c[K.C_OBS + 2 * K.K_MAX:K.C_OBS + 2 * K.K_MAX + n], np.full(m, -PREVIEW_BOUND)))
    hi = np.concatenate((c[K.C_OBS + 3 * K.K_MAX:K.C_OBS + 3 * K.K_MAX + n], np.full(m, PREVIEW_BOUND)))
    return lo.astype(np.float32), hi.astype(np.float32)


def single_spaces(cfg: EnvConfig):
    """(action space, observation space) of one env: volts in [0, v_max] or [-1, 1] with
    ``normalized_action``; the selected signals' finite bounds."""
    from gymnasium import spaces

    if cfg.normalized_action:
        action = spaces.Box(-1.0, 1.0, (1,), np.float32)
    else:
        action = spaces.Box(0.0, cfg.voltage_max, (1,), np.float32)
    lo, hi = obs_bounds(cfg)
    return action, spaces.Box(lo, hi, dtype=np.float32)


def spec_with_steps(spec: Any, steps: int) -> Any:
    """A copy of a gymnasium ``EnvSpec`` with ``max_episode_steps=steps`` (None stays None).

    The envs' ``spec`` setter stores this: gymnasium's ``make`` writes a spec with
    ``max_episode_steps=None`` (the registration sets none, so that it adds no TimeLimit), while
    the env truncates at its own ``episode_seconds``."""
    return None if spec is None else replace(spec, max_episode_steps=int(steps))


def _randomized(params: Any, entries: Mapping[str, Any], rng: np.random.Generator) -> tuple[Any, dict[str, float]]:
    scales = {key: float(draw_value(value, rng)) for key, value in entries.items()}
    return replace(params, **{k: getattr(params, k) * s for k, s in scales.items()}), scales


_EPISODE_ZEROS = np.zeros(K.N_EPISODE)  # the episode block of a fresh spec row (then its key)


def draw_episode(cfg: EnvConfig, rng: np.random.Generator, road: Any = None,
                 row: bool = True) -> tuple[np.ndarray | None, dict[str, Any]]:
    """Draw one episode's spec through ``rng``: the road (``road``, else ``cfg.road``, else a draw
    from ``cfg.road_mixture``), the optional parameter randomisation and the sensor-noise key.

    Returns the kernel's spec row (None with ``row=False``: the same draws, for the info alone)
    and the reset info (``road_spec``, and ``vehicle``/``damper`` with the drawn values when
    randomised).
    """
    spec = road if road is not None else cfg.road
    resolved = cfg.road_sampler(rng) if spec is None else roads.resolve(spec, rng)
    info: dict[str, Any] = {"road_spec": resolved}
    vehicle, damper = cfg.vehicle, cfg.damper
    if "vehicle" in cfg.randomize:
        vehicle, _ = _randomized(vehicle, cfg.randomize["vehicle"], rng)
        info["vehicle"] = asdict(vehicle)
    if "damper" in cfg.randomize:
        damper, _ = _randomized(damper, cfg.randomize["damper"], rng)
        info["damper"] = {"model": damper.name, **asdict(damper)}
    key = _rng.draw_key(rng)
    if not row:
        return None, info
    out = np.concatenate((_plant_row(vehicle, cfg.damper.name, cfg.damper_input, cfg.voltage_lag),
                          _damper_row(damper), roads.pack(resolved), _EPISODE_ZEROS))
    out[K.O_EPISODE - K.O_SPEC + K.E_KEY] = float(key)
    return out, info


def seeded_episode(cfg: EnvConfig, seed: int, road: Any = None) -> tuple[np.ndarray, dict[str, Any]]:
    """The spec row and resolved road of the episode that an env's ``reset(seed=seed)`` starts
    (``road`` overriding the drawn road like ``options={"road": ...}``)."""
    from gymnasium.utils import seeding

    rng, _ = seeding.np_random(int(seed))
    row, info = draw_episode(cfg, rng, road)
    return row, info["road_spec"]


class Batch:
    """N quarter cars in the kernel's arrays, with their output buffers.

    Layout (``kernel.layout``): ``W`` (WIDTH, N), ``sig`` and ``final_sig`` (N_SIG, N), ``out`` (N_OUT, N),
    ``flags`` (N_FLAG + masks, N) bool: one row per variable; ``obs`` and ``final_obs`` (N, n_obs)
    float32. ``masks``: rows of True after the flags, that the kernel writes every step (the
    vector env's info masks).
    """

    def __init__(self, cfg: EnvConfig, num_envs: int, autoreset: int = K.AUTORESET_NONE,
                 max_steps: int | None = None, record: bool = False, parallel: bool = False,
                 energies: bool | None = None, masks: int = 0) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        n = int(num_envs)
        self.cfg = cfg
        self.num_envs = n
        self.W = np.zeros((K.WIDTH, n))
        self.C = config_vector(cfg, autoreset, max_steps)
        n_obs = len(cfg.obs_names)  # the kernel writes the signals' columns, ``preview`` the rest
        self.obs = np.zeros((n, n_obs), dtype=np.float32)
        self.sig = np.zeros((K.N_SIG, n))
        self.out = np.zeros((K.N_OUT, n))
        self.flags = np.zeros((K.N_FLAG + masks, n), dtype=np.bool_)
        self.final_obs = np.zeros((n, n_obs), dtype=np.float32)
        self.final_sig = np.zeros((K.N_SIG, n))
        self.rec = np.zeros((n, cfg.n_substeps if record else 0, K.N_SIG))
        self.actions = np.zeros(n)
        self.variant = damper_variant(damper_row(cfg.damper), tuple(cfg.randomize.get("damper", {})))
        #: the kernel's lean loop (``lean``; ``energies``: True for a batch that records them)
        self.lean = lean(cfg, energies)
        #: the same plant and damper parameters in every env (``uniform``); ``set_spec`` holds
        #: every spec to them
        self.uniform = uniform(cfg)
        #: the kernel's W_k filter (``EnvConfig.weighted``)
        self.wk = cfg.weighted
        self._uniform_rows = np.concatenate((plant_row(cfg.vehicle, cfg), damper_row(cfg.damper)))
        self._parallel = parallel
        self._kernel = self.stepper(parallel)
        #: the road preview's tables (None without ``cfg.preview``)
        self.preview = Preview(cfg, n) if cfg.preview else None

    def stepper(self, parallel: bool = False):
        """The batch's compiled step (``kernel.stepper``), serial or parallel."""
        return K.stepper(self.variant, parallel, self.lean, self.uniform, self.wk)

    def use_full_loop(self) -> None:
        """Run the kernel's full loop from the next step on: the energy integrals count from
        there (from the start of the next episode for a whole one)."""
        if self.lean:
            self.lean = False
            self._kernel = self.stepper(self._parallel)

    def set_spec(self, i: int, row: np.ndarray, pending: bool = False) -> None:
        """Env i's spec row (``draw_episode``), or its pending one. ValueError for a spec whose
        plant and damper rows differ from the config's in a batch without vehicle or damper
        randomisation (``uniform``: its kernel reads one env's parameters for all), and for an
        unknown damper model or road component code (the kernel would run it as NaN)."""
        n_pd = K.N_PLANT + K.N_DAMPER
        if self.uniform and not np.array_equal(row[:n_pd], self._uniform_rows):
            raise ValueError("this batch's config randomises neither vehicle nor damper, so every spec must "
                             "have its plant and damper rows (plant_row, damper_row of the config)")
        if damper_model_of(row[K.N_PLANT]).name != self.cfg.damper.name:
            raise ValueError(f"spec row's damper model {damper_model_of(row[K.N_PLANT]).name!r} is not the "
                             f"config's {self.cfg.damper.name!r} (the batch's kernel is compiled for it)")
        check_road_row(row[n_pd:n_pd + K.ROAD_WIDTH], K.COMPONENT)
        off = K.O_PENDING if pending else K.O_SPEC
        self.W[off:off + K.SPEC_WIDTH, i] = row

    def set_pending_roads(self, idx: np.ndarray, road_rows: np.ndarray, keys: np.ndarray) -> None:
        """The pending specs of envs ``idx`` at once: the config's plant and damper rows (for a
        config that randomises neither), the road rows (``roads.pack``, one per env) and the
        kernel keys: what ``set_spec(i, draw_episode(...)[0], pending=True)`` writes."""
        o = K.O_PENDING
        n_pd = K.N_PLANT + K.N_DAMPER
        self.W[o:o + n_pd, idx] = self._uniform_rows[:, None]
        self.W[o + n_pd:o + n_pd + K.ROAD_WIDTH, idx] = road_rows.T
        self.W[o + n_pd + K.ROAD_WIDTH:o + K.SPEC_WIDTH, idx] = 0.0
        self.W[o + K.O_EPISODE - K.O_SPEC + K.E_KEY, idx] = keys

    def reset(self, idx: np.ndarray | None = None) -> None:
        """Start episodes in envs ``idx`` (all when None) from their current specs. ``sig`` and
        ``obs`` become new arrays (the others' values copied), so arrays handed out before keep
        their values."""
        if idx is None:
            idx = np.arange(self.num_envs)
        self.sig = self.sig.copy()
        self.obs = self.obs.copy()
        K.reset_rows(self.W, self.C, np.asarray(idx, dtype=np.int64), self.obs, self.sig)
        if self.preview is not None:
            self.preview.refresh(self.W, idx)
            self.preview.fill(self.W, self.obs)

    def after_step(self, n_reset: int) -> None:
        """The preview columns of a step's observations (and of its final observations for
        SAME_STEP autoresets); nothing without a preview. Call after every kernel step."""
        p = self.preview
        if p is None:
            return
        if n_reset:
            idx = np.flatnonzero(self.out[K.OUT_RESET])
            if self.C[K.C_AUTORESET] == K.AUTORESET_SAME:
                p.fill_final(self.final_obs, self.final_sig[K.G_T], idx, self.cfg.control_dt)
            p.refresh(self.W, idx)
        p.fill(self.W, self.obs)

    def renew(self, sig: bool = True) -> tuple[np.ndarray, ...]:
        """New (uninitialised) ``obs``, ``sig``, ``out`` and ``flags`` arrays for the next step,
        which writes every value of them: the previous step's arrays can then be handed out
        without a copy. ``sig=False`` keeps ``sig`` (for a caller that hands out none of its
        rows). Returns the previous arrays, for ``restore``."""
        previous = (self.obs, self.sig, self.out, self.flags)
        self.obs = np.empty_like(self.obs)
        if sig:
            self.sig = np.empty_like(self.sig)
        self.out = np.empty_like(self.out)
        self.flags = np.empty_like(self.flags)
        return previous

    def restore(self, previous: tuple[np.ndarray, ...]) -> None:
        """Put back the arrays that ``renew`` replaced (after a step that rejected its actions)."""
        self.obs, self.sig, self.out, self.flags = previous

    def step(self, actions: np.ndarray) -> tuple[int, int]:
        """One control step with float64 actions (N,); returns the numbers of envs that
        (auto)reset and that terminated in it. ValueError naming the envs (nothing changed) for
        non-finite actions."""
        n_bad, n_reset, n_terminated = self._kernel(self.W, self.C, actions, self.obs, self.sig, self.out, self.flags,
                                                    self.final_obs, self.final_sig, self.rec)
        if n_bad:
            raise non_finite_error(actions)
        self.after_step(n_reset)
        return n_reset, n_terminated


def non_finite_error(actions: np.ndarray) -> ValueError:
    """The ValueError for non-finite ``actions`` (N,): the envs' indices and values (up to 20)."""
    bad = np.flatnonzero(~np.isfinite(actions))
    shown = bad[:20].tolist()
    more = f" (and {bad.size - 20} more)" if bad.size > 20 else ""
    return ValueError(f"actions must be finite; non-finite action for env(s) {shown}{more}: "
                      f"{actions[bad[:20]].tolist()}")


def divergence_message(t: float) -> str:
    """``info["error"]`` of an env whose step terminated at time t [s]: the integration diverged
    (the kernel keeps the state at its last finite value)."""
    return (f"non-finite state at t = {t:.4f} s: the integration diverged (the state was kept at its last "
            "finite value); reduce sim_dt or check the parameters")


class SingleBatch(Batch):
    """One quarter car for the single env: the arrays of ``Batch(cfg, 1)`` as views of one
    workspace ``F`` that also keeps the kernel's block scratch between steps
    (``kernel.single_size``), so that a step is one compiled call of ``F`` and the action
    (``kernel.single_stepper``): the same blocks, bit for bit, as a batch of one. Resets and
    steps write the views in place (the single env hands out copies)."""

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__(cfg, 1, K.AUTORESET_NONE)
        self.F = np.zeros(K.single_size(cfg.n_substeps))
        self.F[K.F_C:K.F_OUT] = self.C
        self._views()

    def _views(self) -> None:
        #: the compiled step ``step1(F, a)`` (``kernel.single_entry``): one control step with
        #: the already validated action a (a Python float); not pickled (made again on unpickling)
        self.step1 = K.single_entry(self.variant, self.lean, self.uniform, self.wk)
        # the kernel's own views of the workspace (one definition of its layout)
        self.W, self.C, self.actions, self.sig, self.out, self.final_sig = K.single_views(self.F)[0]
        self.obs = K.single_obs(self.F, len(self.cfg.observation))
        self.obs0 = self.obs[0]
        if self.preview is not None:
            self._obs_full = np.zeros((1, len(self.cfg.obs_names)), dtype=np.float32)

    def obs_copy(self) -> np.ndarray:
        """A copy of the observation: the kernel's signals, then the preview's columns."""
        if self.preview is None:
            return self.obs0.copy()
        full = self._obs_full
        full[0, :self.preview.col] = self.obs0
        self.preview.fill(self.W, full)
        return full[0].copy()

    def values(self, rows: Sequence[int]) -> Callable[[], tuple[float, ...]]:
        """``f() -> (reward, terminated, truncated, *signals)``: the last step's reward and flags
        (as floats) and its signals of ``rows`` (increasing ``kernel.SIG`` rows) as Python
        floats, read from the workspace by one precompiled ``struct`` unpacking that skips the
        values in between (faster than ``tolist`` of the span: docs/performance.md). Valid
        while ``F`` is this batch's workspace."""
        fmt = ["=3d"]
        at = K.F_OUT + 3  # reward, terminated, truncated: the first three outputs
        for r in rows:
            if not at <= K.F_SIG + r < K.F_SIG + K.N_SIG:
                raise ValueError(f"signal rows must increase and lie in 0..{K.N_SIG - 1}, got {list(rows)}")
            fmt.append(f"{8 * (K.F_SIG + r - at)}x" if K.F_SIG + r > at else "")
            fmt.append("d")
            at = K.F_SIG + r + 1
        unpack = struct.Struct("".join(fmt)).unpack_from
        return functools.partial(unpack, memoryview(self.F).cast("B"), 8 * K.F_OUT)

    def reset(self, idx: np.ndarray | None = None) -> None:
        """Start the episode from the current spec (in place)."""
        K.reset_rows(self.W, self.C, np.zeros(1, dtype=np.int64), self.obs, self.sig)
        if self.preview is not None:
            self.preview.refresh(self.W, np.zeros(1, dtype=np.int64))

    # the views are rebuilt after unpickling or copying (a pickled view becomes its own array)
    _VIEWS = ("step1", "W", "C", "actions", "sig", "out", "final_sig", "obs", "obs0", "_obs_full")

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._views()
