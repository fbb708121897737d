"""Benchmark row ``mpc_preview``: receding-horizon control over the road preview.

The classical competitor of RL with road preview (``QuarterCarMRAutoPreview-v0``): at every
``replan_every`` control steps it optimises the voltages of the next ``horizon`` seconds (the
preview's reach) on the project's own model, ``qcar_env.mpc.RecedingHorizon`` (the oracle's
rollout machinery on a moving window, warm-started), for the least negated env reward over the
window. Its cell observes the preview (its ``preview`` times), so it runs on the same env as an
RL agent with preview; it takes the car's state from its model (full-state feedback with a
perfect model) and the road only as far as the window reaches. Its cost per control step is in
the cell's report (``extra``: planning seconds per step and car).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np

from qcar_env.config import EnvConfig

from . import controllers as ctl
from .headroom import agent_params

__all__ = ["MPCPreview", "MPCParams"]


@dataclass(frozen=True)
class MPCParams:
    """Settings of the ``mpc_preview`` row (a suite row's ``params:``).

    horizon: the window [s], a whole number of control steps; also the cell's preview reach.
    points: preview points of the cell's observation (evenly spaced up to ``horizon``).
    replan_every: control steps applied from each plan.
    maxiter: L-BFGS-B iterations per plan.
    """

    horizon: float = 0.5
    points: int = 10
    replan_every: int = 2
    maxiter: int = 10

    def __post_init__(self) -> None:
        if not (math.isfinite(float(self.horizon)) and float(self.horizon) > 0):
            raise ValueError(f"mpc_preview: horizon must be a time > 0 [s], got {self.horizon!r}")
        for k in ("points", "replan_every", "maxiter"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"mpc_preview: {k} must be an integer >= 1, got {v!r}")


class MPCPreview:
    """Receding-horizon control over the road preview (see the module docstring)."""

    name = "mpc_preview"
    description = "receding-horizon control over a 0.5 s road preview on the plant's own model (full state)"
    damper: str | None = None
    constant = False
    signals: tuple[str, ...] = ()

    def __init__(self, params: MPCParams) -> None:
        self.params = params
        h = float(params.horizon)
        self.preview = tuple(round(h * (j + 1) / params.points, 9) for j in range(params.points))
        self._mpc = None
        self._cfg: EnvConfig | None = None

    def signals_for(self, cfg: EnvConfig | None = None) -> tuple[str, ...]:
        return ()

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "class": type(self).__name__, "params": asdict(self.params)}

    def bind(self, obs_names: Sequence[str], cfg: EnvConfig) -> None:
        reach = max(cfg.preview, default=0.0)
        if reach + 1e-9 < float(self.params.horizon):
            raise ValueError(f"mpc_preview: its window ({self.params.horizon:g} s) reaches beyond the env's road "
                             f"preview ({reach:g} s)")
        self._cfg = cfg

    def prepare(self, cfg: EnvConfig, seeds: Sequence[int], roads: Sequence[Any], **_: Any) -> None:
        from qcar_env.mpc import RecedingHorizon

        steps = int(round(float(self.params.horizon) / cfg.control_dt))
        self._mpc = RecedingHorizon(cfg, list(seeds), list(roads), horizon=steps,
                                    replan_every=min(self.params.replan_every, steps), maxiter=self.params.maxiter)
        return None

    def reset(self, num_envs: int) -> None:
        if self._mpc is None:
            raise RuntimeError("mpc_preview: call prepare() before reset()")
        if self._mpc.n != int(num_envs):
            raise ValueError(f"mpc_preview: prepared for {self._mpc.n} envs, reset with {num_envs}")

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._mpc is None or self._cfg is None:
            raise RuntimeError("mpc_preview: call bind() and prepare() before act()")
        v = self._mpc.act()
        if self._cfg.normalized_action:
            return 2.0 * v / self._cfg.voltage_max - 1.0
        return v

    __call__ = act

    def cell_extra(self) -> dict[str, Any]:
        return {"mpc_preview": self._mpc.report() if self._mpc is not None else {}}


def _factory(**params: Any) -> MPCPreview:
    return MPCPreview(agent_params(MPCParams, "mpc_preview", params))


if not ctl.is_registered("mpc_preview"):
    ctl.register_agent("mpc_preview", _factory, description=MPCPreview.description)
