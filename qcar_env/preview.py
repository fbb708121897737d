"""Road preview: the road height r(t + τ) ahead of the tyre, as cameras and lidar give it.

A road is a pure function of its spec, the episode's key and t, so the preview is exact: at
every reset the road under the tyre is evaluated once on the control-step grid of the episode
(``kernel.road_profile``, the kernel's own road evaluation, filter included) and each step's
observation gathers r(t + τ_j) from that table. Each τ_j is a whole number of control steps.
With ``preview_noise`` (sd, m) every value gets independent Gaussian noise from the episode's
sensor-noise key (counters apart from those of the signals' noise); values are clipped to the
road's observation bound.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit

from . import _rng
from . import kernel as K

#: bound of every preview value [m] (that of the ``road`` signal, ``config.OBSERVABLE``)
PREVIEW_BOUND = 5.0
#: first noise counter of the preview values: clear of the signals' (step * K_MAX + j)
_NOISE_BASE = 1 << 44
#: the longest look-ahead [s]
MAX_PREVIEW = 10.0
#: the most preview points
MAX_POINTS = 64


def preview_name(tau: float) -> str:
    """The observation name of the road height tau seconds ahead, e.g. ``road_ahead_0.05``."""
    return f"road_ahead_{tau:g}"


def preview_steps(times: Sequence[float], control_dt: float) -> np.ndarray:
    """The look-ahead times as whole numbers of control steps; ValueError for a time that is not
    one, not increasing, non-positive or beyond MAX_PREVIEW."""
    times = [float(t) for t in times]
    if len(times) > MAX_POINTS:
        raise ValueError(f"preview takes at most {MAX_POINTS} look-ahead times, got {len(times)}")
    steps = []
    for tau in times:
        if not (math.isfinite(tau) and 0.0 < tau <= MAX_PREVIEW):
            raise ValueError(f"preview: look-ahead times must be in (0, {MAX_PREVIEW:g}] s, got {tau!r}")
        k = round(tau / control_dt)
        if abs(k * control_dt - tau) > 1e-9 * max(tau, 1.0):
            raise ValueError(f"preview: look-ahead time {tau:g} s is not a whole number of control steps "
                             f"(control_dt = {control_dt:g} s)")
        steps.append(k)
    if any(b <= a for a, b in zip(steps, steps[1:])):
        raise ValueError(f"preview: look-ahead times must increase, got {times}")
    return np.asarray(steps, dtype=np.int64)


@njit(cache=True)
def _fill(table, steps, keys, offsets, std, out, col, rows):
    """out[i, col + j] = table[i, steps[i] + offsets[j]] (+ noise), clipped, for i in rows."""
    m = offsets.shape[0]
    for r in range(rows.shape[0]):
        i = rows[r]
        k = int(steps[r])
        for j in range(m):
            x = table[i, k + offsets[j]]
            if std > 0.0:
                x += std * _rng.normal(keys[i], _NOISE_BASE + k * K.K_MAX + j)
            out[i, col + j] = min(max(x, -PREVIEW_BOUND), PREVIEW_BOUND)


class Preview:
    """The preview tables of a batch of ``n`` envs (``EnvConfig.preview`` non-empty)."""

    def __init__(self, cfg, n: int) -> None:
        self.offsets = preview_steps(cfg.preview, cfg.control_dt)
        self.std = float(cfg.preview_noise)
        self.col = len(cfg.observation)  # the preview's first observation column
        self.n_sub = cfg.n_substeps
        self.h = cfg.sim_dt
        self.length = cfg.max_episode_steps + int(self.offsets[-1]) + 1
        self.table = np.zeros((n, self.length))
        self.keys = np.zeros(n)
        self._all = np.arange(n, dtype=np.int64)

    def refresh(self, W: np.ndarray, idx: np.ndarray) -> None:
        """Tabulate the roads of envs ``idx`` (their current episodes in ``W``)."""
        for i in np.asarray(idx, dtype=np.int64).tolist():
            R = np.ascontiguousarray(W[K.O_ROAD:K.O_ROAD + K.ROAD_WIDTH, i])
            self.table[i] = K.road_profile(R, self.h, self.length, self.n_sub)[0]
            self.keys[i] = W[K.O_EPISODE + K.E_KEY, i]

    def _reach(self, W: np.ndarray, last_step: int) -> None:
        """Lengthen every table to reach step ``last_step`` + the longest look-ahead (a rollout
        longer than the episode)."""
        need = last_step + int(self.offsets[-1]) + 1
        if need > self.length:
            self.length = max(need, 2 * self.length)
            keys = self.keys.copy()
            self.table = np.zeros((self.table.shape[0], self.length))
            self.refresh(W, self._all)
            self.keys[:] = keys

    def fill(self, W: np.ndarray, obs: np.ndarray) -> None:
        """The preview columns of every env's observation at its current step."""
        steps = W[K.O_EPISODE + K.E_STEP]
        self._reach(W, int(steps.max()))
        _fill(self.table, steps, self.keys, self.offsets, self.std, obs, self.col, self._all)

    def fill_final(self, final_obs: np.ndarray, final_t: np.ndarray, idx: np.ndarray, control_dt: float) -> None:
        """The preview columns of the final observations of envs ``idx`` (which reset in the
        same step), from their finished episodes' tables: call before ``refresh``."""
        idx = np.asarray(idx, dtype=np.int64)
        steps = np.rint(final_t[idx] / control_dt)
        _fill(self.table, steps, self.keys, self.offsets, self.std, final_obs, self.col, idx)


__all__ = ["Preview", "preview_name", "preview_steps", "PREVIEW_BOUND", "MAX_PREVIEW"]
