"""The clairvoyant optimum: the best voltage sequence for one known road.

Given the episode's road (spec and seed: a road is a pure function of them), the whole
sequence of commanded voltages, one value per control step, is optimised for minimum ISO 2631-1
a_w (the W_k-weighted r.m.s. body acceleration over the episode) with the r.m.s. dynamic tyre
load ratio held at or below a limit (by default 1.1 times the passive suspension's on the same
road), within the box [0, v_max]. This is the lower bound of semi-active comfort with full road
knowledge (Savaresi & Spelta, ASME J. Dyn. Sys. Meas. Control 129(4), 2007), against which
causal controllers are measured (the benchmark's ``headroom``).

Method: L-BFGS-B (scipy) on (a_w / a_ref)^2 + mu max(0, rho / rho_max - 1)^2, mu raised until the
tyre-load limit holds, from several starts; gradients by forward differences from batched
rollouts of the kernel itself (one env per perturbed voltage, all stepped together, the W_k
filter and the sums run in the kernel), so no second copy of the equations exists. A local
optimum: the bound is conservative, and the starts show how much it depends on where it began.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import minimize

from . import kernel as K
from .batch import Batch, seeded_episode
from .config import EnvConfig

__all__ = ["OracleResult", "Evaluator", "solve", "episode_metrics"]

#: starts that ``solve`` knows by name (constant sequences); arrays may be given too
NAMED_STARTS = ("zero", "mid", "max")


@dataclass
class OracleResult:
    """The optimised sequence of one episode and how it was found.

    Attributes:
        voltages: commanded voltage per control step [V], shape (steps,).
        a_w: ISO 2631-1 weighted r.m.s. body acceleration of the sequence [m/s^2].
        tyre_load: r.m.s. dynamic tyre load ratio of the sequence.
        tyre_limit: the limit it was held to (ratio).
        road_spec: the resolved road of the episode.
        starts: per start: its name, a_w, tyre_load, objective, iterations, function evaluations,
            the optimiser's message and whether it converged.
        wall_s: seconds taken.
        chosen: the name of the start whose result was kept.
    """

    voltages: np.ndarray
    a_w: float
    tyre_load: float
    tyre_limit: float
    road_spec: Any
    starts: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    chosen: str = ""

    @property
    def converged(self) -> bool:
        """Whether the chosen start's optimiser reported convergence."""
        return any(s["start"] == self.chosen and s["converged"] for s in self.starts)

    def to_dict(self) -> dict[str, Any]:
        return {"a_w": self.a_w, "tyre_load": self.tyre_load, "tyre_limit": self.tyre_limit,
                "road_spec": self.road_spec, "starts": self.starts, "wall_s": self.wall_s,
                "converged": self.converged, "chosen": self.chosen, "voltages": self.voltages.tolist()}


class Evaluator:
    """a_w and tyre-load ratio of many voltage sequences on one episode, in batched rollouts of
    the kernel (``chunk`` envs at a time), with the serial kernel or the parallel one
    (``parallel``: faster on an otherwise idle machine, far slower where other processes keep
    the cores busy: its threads wait for each other at every step).

    The config's reward, observation and info are replaced by what the evaluation needs (the
    kernel's W_k signals); the physics, roads and randomisation are the config's own.
    """

    def __init__(self, cfg: EnvConfig, seed: int, road: Any = None, steps: int | None = None,
                 chunk: int = 1024, parallel: bool = False) -> None:
        self.cfg = replace(cfg, observation=("z_s",), obs_noise={}, info_keys=("a_w_rms", "tyre_load_rms"))
        self.row, self.road_spec = seeded_episode(cfg, seed, road)
        self.steps = cfg.max_episode_steps if steps is None else int(steps)
        if self.steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps!r}")
        self.v_max = cfg.voltage_max
        self.chunk = int(chunk)
        self.parallel = bool(parallel)
        self._batches: dict[int, Batch] = {}

    def _batch(self, n: int) -> Batch:
        b = self._batches.get(n)
        if b is None:
            b = Batch(self.cfg, n, K.AUTORESET_NONE, max_steps=0, parallel=self.parallel and n >= 256,
                      energies=False)
            for i in range(n):
                b.set_spec(i, self.row)
            self._batches[n] = b
        return b

    def __call__(self, voltages: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a_w, tyre_load) of each row of ``voltages`` (m, steps) [V], or of one sequence."""
        u = np.asarray(voltages, dtype=np.float64)
        one = u.ndim == 1
        u = np.atleast_2d(u)
        if u.shape[1] != self.steps:
            raise ValueError(f"voltages must have {self.steps} values per sequence, got shape {u.shape}")
        aw = np.empty(u.shape[0])
        tl = np.empty(u.shape[0])
        for lo in range(0, u.shape[0], self.chunk):
            part = u[lo:lo + self.chunk]
            b = self._batch(part.shape[0])
            b.reset()
            cols = np.ascontiguousarray(part.T)
            for k in range(self.steps):
                b.step(cols[k])
            aw[lo:lo + part.shape[0]], tl[lo:lo + part.shape[0]] = self._final(b)
        return (aw[0], tl[0]) if one else (aw, tl)


    def forward_differences(self, u: np.ndarray, h: np.ndarray, group: int = 128) -> tuple[np.ndarray, np.ndarray]:
        """(a_w, tyre_load) of the sequence ``u`` (element 0) and of the sequences u + h[k] e_k,
        k < steps (element k + 1). A change at step k changes nothing before it, so each group of
        ``group`` perturbed steps starts from the state of the nominal rollout at its first step
        (its columns of the batch array copied: the same values as rollouts from the start) and
        steps only from there: about half the env-steps of full rollouts."""
        u = np.asarray(u, dtype=np.float64)
        n = self.steps
        starts = list(range(0, n, group))
        nominal = self._batch(1)
        nominal.reset()
        snapshots = {}
        for k in range(n):
            if k in starts:
                snapshots[k] = nominal.W[:, 0].copy()
            nominal.step(u[k:k + 1].copy())
        aw = np.empty(n + 1)
        tl = np.empty(n + 1)
        (aw[0],), (tl[0],) = self._final(nominal)
        for s0 in starts:
            m = min(group, n - s0)
            b = self._batch(m)
            b.W[:] = snapshots[s0][:, None]
            cols = np.repeat(u[s0:, None], m, axis=1)  # (steps - s0, m): env j perturbs step s0 + j
            j = np.arange(m)
            cols[j, j] += h[s0:s0 + m]
            for k in range(n - s0):
                b.step(cols[k])
            a, t = self._final(b)
            aw[1 + s0:1 + s0 + m] = a
            tl[1 + s0:1 + s0 + m] = t
        return aw, tl

    @staticmethod
    def _final(b: Batch) -> tuple[np.ndarray, np.ndarray]:
        """The episode's a_w and tyre-load r.m.s. of every env of a batch after its last step
        (inf for a diverged env)."""
        bad = b.out[K.OUT_STATUS] != K.STATUS_OK
        return np.where(bad, np.inf, b.sig[K.G_AWRMS]), np.where(bad, np.inf, b.sig[K.G_TLRMS])


def episode_metrics(cfg: EnvConfig, seed: int, voltages: np.ndarray | float, road: Any = None) -> tuple[float, float]:
    """(a_w, tyre load ratio) of one voltage sequence (or a constant) on the episode of ``seed``."""
    ev = Evaluator(cfg, seed, road)
    u = np.broadcast_to(np.asarray(voltages, dtype=np.float64), (ev.steps,))
    aw, tl = ev(u)
    return float(aw), float(tl)


def passive_tyre_load(cfg: EnvConfig, seed: int, road: Any = None) -> tuple[float, float]:
    """(a_w, tyre load ratio) of the passive suspension (the vehicle's own c_s, no MR damper) on
    the episode of ``seed``."""
    return episode_metrics(replace(cfg, damper=_passive()), seed, 0.0, road)


def _passive():
    from .dampers import make_damper

    return make_damper("passive")


def solve(cfg: EnvConfig, seed: int, road: Any = None, *, tyre_limit: float | None = None,
          tyre_factor: float = 1.1, starts: Sequence[str | np.ndarray] | Mapping[str, np.ndarray] = ("zero", "mid"),
          step: float = 1e-4, maxiter: int = 400, time_limit: float | None = None, penalty: float = 1e3,
          rounds: int = 3, chunk: int = 1024, parallel: bool = False, verbose: bool = False) -> OracleResult:
    """The clairvoyant voltage sequence of the episode that ``reset(seed=seed)`` starts.

    ``tyre_limit``: the r.m.s. dynamic tyre load ratio not to exceed; None: ``tyre_factor`` times
    the passive suspension's on the same road. ``starts``: names (``zero``, ``mid``, ``max``: a
    constant 0, v_max / 2, v_max) or sequences [V] (a mapping names them). ``step``: the forward
    difference [V]. ``maxiter`` and ``time_limit`` [s] bound each start's optimisation; ``penalty``
    weighs the tyre-load excess, raised tenfold for up to ``rounds`` rounds while the limit is
    exceeded by more than 0.1 %. ``chunk`` and ``parallel``: the rollouts' batches (``Evaluator``).
    ``verbose`` prints each start's progress.
    """
    t_start = time.perf_counter()
    ev = Evaluator(cfg, seed, road, chunk=chunk, parallel=parallel)
    if tyre_limit is None:
        _, tl_passive = passive_tyre_load(cfg, seed, road)
        tyre_limit = tyre_factor * tl_passive
    if not (math.isfinite(tyre_limit) and tyre_limit > 0):
        raise ValueError(f"tyre_limit must be a finite number > 0, got {tyre_limit!r}")
    n, v_max = ev.steps, ev.v_max
    named = dict(starts) if isinstance(starts, Mapping) else {
        (s if isinstance(s, str) else f"start_{i}"): s for i, s in enumerate(starts)}
    x0s: dict[str, np.ndarray] = {}
    for name, s in named.items():
        if isinstance(s, str):
            if s not in NAMED_STARTS:
                raise ValueError(f"unknown start {s!r}; valid: {list(NAMED_STARTS)} or a sequence of {n} voltages")
            s = {"zero": 0.0, "mid": 0.5 * v_max, "max": v_max}[s]
        x0 = np.broadcast_to(np.asarray(s, dtype=np.float64), (n,)).copy()
        if x0.shape != (n,) or not np.isfinite(x0).all():
            raise ValueError(f"start {name!r} must be {n} finite voltages")
        x0s[name] = np.clip(x0, 0.0, v_max)
    aw_ref, _ = ev(x0s[next(iter(x0s))])
    aw_ref = float(aw_ref) if math.isfinite(aw_ref) and aw_ref > 0 else 1.0

    # (the penalty's optimum lies slightly beyond its threshold: aim 0.1 % inside the limit)
    target = tyre_limit * (1.0 - 1e-3)

    def objective(aw: np.ndarray, tl: np.ndarray, mu: float) -> np.ndarray:
        return (aw / aw_ref) ** 2 + mu * np.maximum(0.0, tl / target - 1.0) ** 2

    results = []
    for name, x0 in x0s.items():
        x = x0
        mu = penalty
        nit = nfev = 0
        message, converged = "", False
        t0 = time.perf_counter()
        for _ in range(max(1, rounds)):
            def fun(u: np.ndarray) -> tuple[float, np.ndarray]:
                # the nominal sequence and one forward (or, at v_max, backward) difference per step
                h = np.where(u + step <= v_max, step, -step)
                aw, tl = ev.forward_differences(u, h)
                f = objective(aw, tl, mu)
                return float(f[0]), (f[1:] - f[0]) / h

            def stop(intermediate_result: Any) -> None:
                if verbose:
                    print(f"oracle {name}: f {intermediate_result.fun:.6g}  {time.perf_counter() - t0:.1f} s", flush=True)
                if time_limit is not None and time.perf_counter() - t0 > time_limit:
                    raise StopIteration

            res = minimize(fun, x, jac=True, method="L-BFGS-B", bounds=[(0.0, v_max)] * n, callback=stop,
                           options={"maxiter": maxiter, "maxcor": 20, "ftol": 1e-12, "gtol": 1e-9})
            x = np.clip(res.x, 0.0, v_max)
            nit += int(res.nit)
            nfev += int(res.nfev)
            message, converged = str(res.message), bool(res.success)
            _, tl = ev(x)
            if tl <= tyre_limit or (time_limit is not None and time.perf_counter() - t0 > time_limit):
                break
            mu *= 10.0
        aw, tl = ev(x)
        results.append({"start": name, "a_w": float(aw), "tyre_load": float(tl),
                        "objective": float(objective(np.array([aw]), np.array([tl]), penalty)[0]),
                        "iterations": nit, "evaluations": nfev, "message": message, "converged": converged,
                        "feasible": bool(tl <= tyre_limit), "seconds": time.perf_counter() - t0,
                        "voltages": x})
    feasible = [r for r in results if r["feasible"]] or results
    best = min(feasible, key=lambda r: r["a_w"] if r["feasible"] else r["objective"])
    starts_out = [{k: v for k, v in r.items() if k != "voltages"} for r in results]
    return OracleResult(voltages=best["voltages"], a_w=best["a_w"], tyre_load=best["tyre_load"],
                        tyre_limit=float(tyre_limit), road_spec=ev.road_spec, starts=starts_out,
                        wall_s=time.perf_counter() - t_start, chosen=best["start"])
