"""Benchmark rows that prepare themselves per cell: the clairvoyant ``oracle`` and the best
passive damper ``passive_best`` (docs/controllers.md, "Reference rows").

Both use the benchmark's preparation hook: before a cell's rollout, ``run_cell`` calls

    cfg2 = agent.prepare(cfg, seeds, roads, suite=suite, scenario=scenario)

with the cell's env config, the reported seeds and their roads (env i of the rollout draws its
episode from ``seeds[i]`` and ``roads[i]``). ``prepare`` may return an EnvConfig that replaces
the cell's (same damper model name; ``passive_best`` uses it to set its damping) or None. After
the rollout ``agent.cell_extra()`` (a JSON-able mapping) is stored with the cell (its JSON's
``extra``) and shown in results.md.

* ``oracle``: for every reported seed, ``qcar_env.oracle.solve`` finds the voltage sequence of
  least ISO 2631-1 a_w with the r.m.s. dynamic tyre load ratio at most ``tyre_factor`` (1.1)
  times the passive suspension's on the same road, and the rollout replays the sequences open
  loop (``act`` returns the k-th voltage of each env's sequence at step k).
* ``passive_best``: the constant damping coefficient c* that minimises the mean a_w over the
  suite's *validation* seeds (never the reported ones) with the mean tyre load at most
  ``tyre_factor`` times the passive suspension's there; the reported seeds then run on the
  damper ``{model: variable, c_min: c*, c_max: c*}`` (a viscous damper c*) at 0 V.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from qcar_env.config import EnvConfig

from . import controllers as ctl

__all__ = ["OpenLoop", "Oracle", "OracleParams", "PassiveBest", "PassiveBestParams", "scores", "solve_seed",
           "ORACLE_STARTS", "agent_params"]

#: start names of the oracle row: the constant sequences of ``qcar_env.oracle`` and ``skyhook``, the
#: closed-loop command sequence of ``skyhook_agent`` (with the suite's gains) on the same episode
ORACLE_STARTS = ("zero", "mid", "max", "skyhook")


def agent_params(cls: type, name: str, given: Mapping[str, Any]) -> Any:
    """The settings dataclass ``cls`` of the agent ``name`` from a suite row's ``params:``;
    ValueError naming the valid keys for an unknown one."""
    valid = [f.name for f in fields(cls)]
    for k in given:
        if k not in valid:
            raise ValueError(f"unknown parameter {k!r} for agent {name!r}; valid keys: {valid}")
    return cls(**dict(given))


class OpenLoop:
    """Replays one command sequence per env: at step k env i gets ``sequences[i, k]`` [V]
    (the last value once past the end); no observation is read."""

    name = "open_loop"
    damper: str | None = None
    constant = False
    signals: tuple[str, ...] = ()

    def __init__(self, sequences: np.ndarray | None = None) -> None:
        self.sequences = None if sequences is None else np.atleast_2d(np.asarray(sequences, dtype=np.float64))
        self._cfg: EnvConfig | None = None
        self._k = 0

    def signals_for(self, cfg: EnvConfig | None = None) -> tuple[str, ...]:
        return ()

    def bind(self, obs_names: Sequence[str], cfg: EnvConfig) -> None:
        self._cfg = cfg

    def reset(self, num_envs: int) -> None:
        if self.sequences is None:
            raise RuntimeError(f"{self.name}: no sequences (call prepare() first)")
        if self.sequences.shape[0] != int(num_envs):
            raise ValueError(f"{self.name}: {self.sequences.shape[0]} sequences for {num_envs} envs")
        self._k = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._cfg is None or self.sequences is None:
            raise RuntimeError(f"{self.name}: call bind() and prepare() before act()")
        k = min(self._k, self.sequences.shape[1] - 1)
        self._k += 1
        v = self.sequences[:, k].copy()
        if self._cfg.normalized_action:
            return 2.0 * v / self._cfg.voltage_max - 1.0
        return v

    __call__ = act


# --------------------------------------------------------------------------- oracle
@dataclass(frozen=True)
class OracleParams:
    """Solver settings of the ``oracle`` row (a suite row's ``params:``).

    starts: start sequences, names of :data:`ORACLE_STARTS` (``zero``, ``mid``, ``max``: constant
        0, v_max/2, v_max; ``skyhook``: the closed-loop command sequence of ``skyhook_agent``).
    maxiter: L-BFGS-B iterations per start (and penalty round).
    time_limit: seconds per start (None: no limit); the solve stops at the first iteration past it.
    tyre_factor: the tyre-load limit is tyre_factor x the passive suspension's on the same road.
    step: forward-difference step [V]; penalty, rounds: the tyre-load penalty and its increases.
    skyhook_agent: the agent whose closed-loop sequence is the ``skyhook`` start.
    parallel: the parallel kernel for the solver's batched rollouts (faster only on idle cores).
    """

    starts: tuple[str, ...] = ("mid", "skyhook")
    maxiter: int = 400
    time_limit: float | None = 20.0
    tyre_factor: float = 1.1
    step: float = 1e-4
    penalty: float = 1e3
    rounds: int = 3
    skyhook_agent: str = "skyhook_onoff"
    parallel: bool = False

    def __post_init__(self) -> None:
        starts = (self.starts,) if isinstance(self.starts, str) else tuple(str(s) for s in self.starts)
        if not starts:
            raise ValueError("oracle: starts must name at least one start")
        for s in starts:
            if s not in ORACLE_STARTS:
                raise ValueError(f"oracle: unknown start {s!r}; valid starts: {list(ORACLE_STARTS)}")
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "maxiter", int(self.maxiter))
        object.__setattr__(self, "rounds", int(self.rounds))
        for k in ("tyre_factor", "step", "penalty"):
            v = float(getattr(self, k))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"oracle: {k} must be a finite number > 0, got {getattr(self, k)!r}")
            object.__setattr__(self, k, v)
        if self.time_limit is not None:
            v = float(self.time_limit)
            if not v > 0:
                raise ValueError(f"oracle: time_limit must be > 0 or null, got {self.time_limit!r}")
            object.__setattr__(self, "time_limit", v)
        if self.maxiter < 1:
            raise ValueError(f"oracle: maxiter must be >= 1, got {self.maxiter}")
        if not ctl.is_registered(str(self.skyhook_agent)):
            raise ValueError(f"oracle: unknown skyhook_agent {self.skyhook_agent!r}; valid agents: {ctl.agent_names()}")
        object.__setattr__(self, "parallel", bool(self.parallel))


class Oracle(OpenLoop):
    """The clairvoyant optimum of every reported seed's episode, replayed open loop."""

    name = "oracle"
    description = "clairvoyant optimum: per-episode voltage sequence (qcar_env.oracle), replayed open loop"
    citation = "Savaresi & Spelta 2007, ASME JDSMC 129(4) (clairvoyant bound); qcar_env.oracle"

    def __init__(self, params: OracleParams, setting: str | None = None) -> None:
        super().__init__()
        self.params = params
        self.setting = setting
        self.reports: list[dict[str, Any]] = []

    def _skyhook(self) -> Any:
        return ctl.make_agent(self.params.skyhook_agent, setting=self.setting)

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "class": type(self).__name__, "params": asdict(self.params),
                             "setting": self.setting}
        if "skyhook" in self.params.starts:
            sky = self._skyhook()
            d["skyhook_start"] = sky.describe() if hasattr(sky, "describe") else {"name": self.params.skyhook_agent}
        return d

    def _skyhook_sequences(self, cfg: EnvConfig, seeds: Sequence[int], roads: Sequence[Any]) -> np.ndarray:
        from qcar_env.simulation import rollout

        sky = self._skyhook()
        sig = tuple(getattr(sky, "signals_for", lambda c: getattr(sky, "signals", ()))(cfg))
        obs = tuple(cfg.observation) + tuple(s for s in sig if s not in cfg.observation)
        c = replace(cfg, observation=obs)
        sky.bind(list(c.observation), c)
        tr = rollout(c, sky, list(seeds), roads=list(roads), record="control")
        return np.asarray(tr.voltage_cmd[:, 1:], dtype=np.float64)  # sample k+1: the command of step k

    def prepare(self, cfg: EnvConfig, seeds: Sequence[int], roads: Sequence[Any], *, suite: Any = None,
                scenario: Any = None, mapper: Callable[..., list] | None = None) -> None:
        """Solve every seed's episode (:func:`solve_seed`); ``mapper(fn, arglists)`` (default: in
        turn) may run the solves in parallel, e.g. as Ray tasks; the results do not depend on it."""
        p = self.params
        seeds = [int(s) for s in seeds]
        sky = self._skyhook_sequences(cfg, seeds, roads) if "skyhook" in p.starts else None
        args = [(cfg, seed, roads[i], p, None if sky is None else sky[i]) for i, seed in enumerate(seeds)]
        done = mapper(solve_seed, args) if mapper is not None else [solve_seed(*a) for a in args]
        U = np.empty((len(seeds), cfg.max_episode_steps))
        self.reports = []
        for i, (voltages, report) in enumerate(done):
            U[i] = voltages
            self.reports.append(report)
        self.sequences = U
        return None

    def cell_extra(self) -> dict[str, Any]:
        return {"oracle": self.reports}


def solve_seed(cfg: EnvConfig, seed: int, road: Any, params: OracleParams, skyhook: np.ndarray | None = None
               ) -> tuple[np.ndarray, dict[str, Any]]:
    """One oracle solve (``qcar_env.oracle.solve``) of a seed's episode with the row's settings;
    ``skyhook`` is the closed-loop skyhook sequence (the ``skyhook`` start). (voltages, report)."""
    from qcar_env import oracle

    p = params
    starts: dict[str, Any] = {s: (skyhook if s == "skyhook" else s) for s in p.starts}
    aw_p, tl_p = oracle.passive_tyre_load(cfg, seed, road)
    res = oracle.solve(cfg, seed, road, tyre_limit=p.tyre_factor * tl_p, starts=starts, step=p.step,
                       maxiter=p.maxiter, time_limit=p.time_limit, penalty=p.penalty, rounds=p.rounds,
                       parallel=p.parallel)
    best = min(res.starts, key=lambda s: (not s["feasible"], s["a_w"] if s["feasible"] else s["objective"]))
    report = {
        "seed": int(seed), "a_w": res.a_w, "tyre_load": res.tyre_load, "tyre_limit": res.tyre_limit,
        "passive_a_w": aw_p, "passive_tyre_load": tl_p, "converged": res.converged,
        "feasible": bool(res.tyre_load <= res.tyre_limit * 1.001), "best_start": best["start"],
        "starts": res.starts, "wall_s": res.wall_s, "voltages": res.voltages.tolist()}
    return res.voltages, report


def _oracle_factory(*, setting: str | None = None, **params: Any) -> Oracle:
    return Oracle(agent_params(OracleParams, "oracle", params), setting=setting)


# --------------------------------------------------------------------------- passive_best
@dataclass(frozen=True)
class PassiveBestParams:
    """Settings of the ``passive_best`` row (a suite row's ``params:``).

    c_range: [low, high] of the sweep of the damping coefficient [N s/m].
    points: log-spaced coefficients of the first sweep; refine: rounds of refinement, each
        ``refine_points`` coefficients between the neighbours of the best one so far.
    tyre_factor: the mean tyre load must stay within tyre_factor x the passive suspension's.
    """

    c_range: tuple[float, float] = (200.0, 4000.0)
    points: int = 16
    refine: int = 2
    refine_points: int = 6
    tyre_factor: float = 1.1

    def __post_init__(self) -> None:
        lo, hi = (float(x) for x in self.c_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise ValueError(f"passive_best: c_range must be [low, high] with 0 <= low < high, got {self.c_range!r}")
        object.__setattr__(self, "c_range", (lo, hi))
        for k, least in (("points", 2), ("refine", 0), ("refine_points", 1)):
            v = int(getattr(self, k))
            if v < least:
                raise ValueError(f"passive_best: {k} must be >= {least}, got {getattr(self, k)!r}")
            object.__setattr__(self, k, v)
        v = float(self.tyre_factor)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"passive_best: tyre_factor must be > 0, got {self.tyre_factor!r}")
        object.__setattr__(self, "tyre_factor", v)


def scores(cfg: EnvConfig, policy: Any, seeds: Sequence[int], roads: Sequence[Any], skip: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """(a_w, rms tyre load ratio) per seed of a rollout: the benchmark's metrics
    (``wk_rms_body_acceleration``, ``rms_tyre_load_ratio`` of ``qcar_env.metrics.summarize``)."""
    from qcar_env.metrics import summarize
    from qcar_env.simulation import rollout

    tr = rollout(cfg, policy, list(seeds), roads=list(roads), record="substep")
    aw, tl = np.empty(len(seeds)), np.empty(len(seeds))
    for i in range(len(seeds)):
        m = summarize(tr.select(i), tr.dt, cfg.vehicle.static_load, skip=skip)
        aw[i], tl[i] = m["wk_rms_body_acceleration"], m["rms_tyre_load_ratio"]
    return aw, tl


def constant_damper(c: float) -> Any:
    """The viscous damper c [N s/m]: the ideal variable damper with c_min = c_max = c."""
    from qcar_env.dampers import make_damper

    return make_damper({"model": "variable", "c_min": float(c), "c_max": float(c)})


class PassiveBest:
    """A constant damper c*, chosen per scenario on the suite's validation seeds."""

    name = "passive_best"
    description = "best passive damper c* (min a_w, tyre load <= 1.1x passive) on the validation seeds"
    citation = "tuned passive reference"
    damper = "variable"
    constant = True
    signals: tuple[str, ...] = ()
    #: the benchmark's config hash then covers the suite's validation seeds
    uses_validation_seeds = True

    def __init__(self, params: PassiveBestParams) -> None:
        self.params = params
        self.report: dict[str, Any] = {}
        self._cfg: EnvConfig | None = None

    def signals_for(self, cfg: EnvConfig | None = None) -> tuple[str, ...]:
        return ()

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "class": type(self).__name__, "params": asdict(self.params)}

    def bind(self, obs_names: Sequence[str], cfg: EnvConfig) -> None:
        self._cfg = cfg

    def reset(self, num_envs: int) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        n = np.asarray(obs).reshape(-1, np.asarray(obs).shape[-1]).shape[0]
        if self._cfg is not None and self._cfg.normalized_action:
            return np.full(n, -1.0)
        return np.zeros(n)

    __call__ = act

    def choose(self, cfg: EnvConfig, seeds: Sequence[int], road: Any, skip: float = 0.0) -> dict[str, Any]:
        """Sweep c on ``seeds`` (the validation seeds): the report with ``c_star``."""
        from qcar_env.dampers import make_damper

        p = self.params
        t0 = time.perf_counter()
        seeds = [int(s) for s in seeds]
        roads = [road] * len(seeds)
        aw_p, tl_p = scores(replace(cfg, damper=make_damper("passive")), 0.0, seeds, roads, skip)
        limit = p.tyre_factor * float(np.mean(tl_p))
        done: dict[float, tuple[float, float]] = {}

        def run(cs: Sequence[float]) -> None:
            for c in cs:
                c = float(round(c, 6))
                if c not in done:
                    aw, tl = scores(replace(cfg, damper=constant_damper(c)), 0.0, seeds, roads, skip)
                    done[c] = (float(np.mean(aw)), float(np.mean(tl)))

        def best() -> float:
            ok = [c for c, (aw, tl) in done.items() if tl <= limit]
            if ok:
                return min(ok, key=lambda c: (done[c][0], c))
            return min(done, key=lambda c: (done[c][1], c))  # none feasible: the least tyre load

        lo, hi = p.c_range
        grid = np.geomspace(max(lo, 1e-6), hi, p.points) if lo > 0 else np.linspace(lo, hi, p.points)
        run(grid)
        for _ in range(p.refine):
            cs = sorted(done)
            b = cs.index(best())
            a, z = cs[max(b - 1, 0)], cs[min(b + 1, len(cs) - 1)]
            run(np.linspace(a, z, p.refine_points + 2)[1:-1])
        c_star = best()
        aw, tl = done[c_star]
        vp = cfg.vehicle
        parallel = vp.c_s if vp.c_s_semi_active is None else vp.c_s_semi_active
        return {"c_star": c_star, "c_total": c_star + parallel, "a_w": aw, "tyre_load": tl,
                "tyre_limit": limit, "feasible": bool(tl <= limit), "passive_a_w": float(np.mean(aw_p)),
                "passive_tyre_load": float(np.mean(tl_p)), "passive_c_s": vp.c_s, "validation_seeds": seeds,
                "sweep": [[c, *done[c]] for c in sorted(done)], "seconds": time.perf_counter() - t0}

    def prepare(self, cfg: EnvConfig, seeds: Sequence[int], roads: Sequence[Any], *, suite: Any = None,
                scenario: Any = None) -> EnvConfig:
        if suite is None or scenario is None:
            raise ValueError("passive_best needs the suite (its validation_seeds) and the scenario")
        val = list(suite.validation_seeds)
        overlap = sorted(set(val) & {int(s) for s in seeds})
        if overlap:
            raise ValueError(f"passive_best: validation seeds {overlap} are also reported seeds")
        self.report = self.choose(cfg, val, scenario.road, scenario.skip)
        return replace(cfg, damper=constant_damper(self.report["c_star"]))

    def cell_extra(self) -> dict[str, Any]:
        return {"passive_best": self.report}


def _passive_best_factory(**params: Any) -> PassiveBest:
    return PassiveBest(agent_params(PassiveBestParams, "passive_best", params))


for _name, _factory, _desc in (("oracle", _oracle_factory, Oracle.description),
                               ("passive_best", _passive_best_factory, PassiveBest.description)):
    if not ctl.is_registered(_name):
        ctl.register_agent(_name, _factory, description=_desc)
