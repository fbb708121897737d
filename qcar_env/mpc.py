"""Receding-horizon control with road preview: the oracle's machinery on a moving window.

At every re-plan the voltages of the next ``horizon`` control steps are optimised from the
car's current state for the least cost over that window: the negated env reward (for
QuarterCarMRAuto-v0 the W_k-weighted acceleration, tyre-load and travel terms), with the road
known over the window only (what a preview of ``horizon`` steps shows). The first
``replan_every`` voltages are applied, the window moves on, and the next plan starts from the
last one shifted (warm start).

The model is the plant itself: a shadow batch of the same episodes, stepped with the applied
voltages, gives the exact state (full-state feedback with a perfect model; the road beyond the
window stays unknown). Costs and gradients come from batched rollouts of the kernel (one env per
perturbed voltage, as ``oracle.Evaluator.forward_differences``); L-BFGS-B (scipy) solves each
window within [0, v_max].
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Sequence

import numpy as np
from scipy.optimize import minimize

from . import kernel as K
from .batch import Batch, seeded_episode
from .config import EnvConfig

__all__ = ["RecedingHorizon"]


class RecedingHorizon:
    """Receding-horizon controllers of the episodes of ``seeds`` (one per env, batched).

    Args:
        cfg: the env config (physics, road, reward).
        seeds, roads: the episodes (``reset(seed=seeds[i], options={"road": roads[i]})``).
        horizon: window length in control steps (at most the preview's reach).
        replan_every: control steps applied from each plan.
        maxiter: L-BFGS-B iterations per plan.
        step: forward-difference step [V].
    """

    def __init__(self, cfg: EnvConfig, seeds: Sequence[int], roads: Sequence[Any] | None = None, *,
                 horizon: int = 50, replan_every: int = 1, maxiter: int = 15, step: float = 1e-4) -> None:
        if horizon < 1 or replan_every < 1 or replan_every > horizon:
            raise ValueError(f"need 1 <= replan_every <= horizon, got horizon={horizon}, replan_every={replan_every}")
        self.cfg = replace(cfg, observation=("z_s",), obs_noise={}, info_keys=(), preview=(), preview_noise=0.0,
                           normalized_action=False)
        self.n = len(seeds)
        self.horizon = int(horizon)
        self.replan_every = int(replan_every)
        self.maxiter = int(maxiter)
        self.step_v = float(step)
        self.v_max = cfg.voltage_max
        roads = [None] * self.n if roads is None else list(roads)
        self.shadow = Batch(self.cfg, self.n, K.AUTORESET_NONE, max_steps=0, energies=False)
        for i, (s, r) in enumerate(zip(seeds, roads)):
            self.shadow.set_spec(i, seeded_episode(cfg, s, r)[0])
        self.shadow.reset()
        m = self.n * (self.horizon + 1)  # per env: the nominal plan and one perturbed step each
        self._window = Batch(self.cfg, m, K.AUTORESET_NONE, max_steps=0, energies=False)
        self._plan = np.zeros((self.n, self.horizon))
        self._k = 0
        self.seconds = 0.0  # time spent planning
        self.plans = 0

    def _costs(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Window costs (n,) of the plans U (n, H) and, per env, of U + h e_j (n, H)."""
        n, H = self.n, self.horizon
        h = np.where(U + self.step_v <= self.v_max, self.step_v, -self.step_v)
        b = self._window
        b.W[:] = np.repeat(self.shadow.W, H + 1, axis=1)
        cols = np.repeat(U[:, None, :], H + 1, axis=1)  # (n, H + 1, H): variant j + 1 perturbs step j
        j = np.arange(H)
        cols[:, j + 1, j] += h
        cols = np.ascontiguousarray(cols.reshape(n * (H + 1), H).T)
        cost = np.zeros(n * (H + 1))
        for k in range(H):
            b.step(cols[k])
            cost -= b.out[K.OUT_REWARD]
        cost[b.out[K.OUT_STATUS] != K.STATUS_OK] = np.inf
        cost = cost.reshape(n, H + 1)
        return cost[:, 0], (cost[:, 1:] - cost[:, :1]) / h

    def plan(self) -> np.ndarray:
        """Re-optimise the window from the current state (warm-started); returns the plan (n, H)."""
        t0 = time.perf_counter()
        n, H = self.n, self.horizon

        def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
            f, g = self._costs(x.reshape(n, H))
            return float(f.sum()), g.reshape(-1)

        res = minimize(fun, self._plan.reshape(-1), jac=True, method="L-BFGS-B",
                       bounds=[(0.0, self.v_max)] * (n * H),
                       options={"maxiter": self.maxiter, "maxcor": 10, "ftol": 1e-10, "gtol": 1e-8})
        self._plan = np.clip(res.x, 0.0, self.v_max).reshape(n, H)
        self.seconds += time.perf_counter() - t0
        self.plans += 1
        return self._plan

    def report(self) -> dict[str, float]:
        """Plans made, planning seconds, and per control step and car: milliseconds and the
        fraction of the control period (real time)."""
        per = self.seconds / max(self._k * self.n, 1)
        return {"plans": self.plans, "plan_seconds": round(self.seconds, 3),
                "ms_per_step_per_car": round(1e3 * per, 3),
                "real_time_factor": round(per / self.cfg.control_dt, 3)}

    def act(self) -> np.ndarray:
        """The voltages (n,) of the current control step (re-planning when due); the shadow steps
        with them."""
        if self._k % self.replan_every == 0:
            if self._k:
                r = self.replan_every  # the plan moves on by the steps applied; its tail repeats
                self._plan = np.concatenate((self._plan[:, r:], np.repeat(self._plan[:, -1:], r, axis=1)), axis=1)
            self.plan()
        u = self._plan[:, self._k % self.replan_every].copy()
        self.shadow.step(u)
        self._k += 1
        return u
