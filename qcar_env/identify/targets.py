"""Target characteristics and synthetic records: :class:`BinghamTarget` (a bi-viscous /
Bingham-plastic force law) and :func:`synthesize` (records from a damper or a force law)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike

from ..dampers import make_damper, response
from .records import Record


@dataclass(frozen=True)
class BinghamTarget:
    """A bi-viscous / Bingham-plastic target characteristic (not a model of the simulator):

        F = c(u) v + F_y(u) tanh(v / v0),   c and F_y affine in u through (0, c_0v), (u_max, c_max)

    Attributes:
        c_0v: viscous coefficient at 0 V [N s/m]. c_max: at u_max [N s/m].
        fy_0v: yield force at 0 V [N]. fy_max: at u_max [N].
        v0: velocity scale of the yield transition [m/s]. u_max: the rated voltage [V].
    """

    c_0v: float
    c_max: float
    fy_0v: float
    fy_max: float
    v0: float = 0.02
    u_max: float = 5.0

    def __post_init__(self) -> None:
        if not (self.v0 > 0 and self.u_max > 0):
            raise ValueError("BinghamTarget.v0 and u_max must be > 0")

    def c(self, u: ArrayLike) -> np.ndarray:
        """Viscous coefficient c(u) [N s/m]."""
        return self.c_0v + (self.c_max - self.c_0v) * np.asarray(u, dtype=float) / self.u_max

    def fy(self, u: ArrayLike) -> np.ndarray:
        """Yield force F_y(u) [N]."""
        return self.fy_0v + (self.fy_max - self.fy_0v) * np.asarray(u, dtype=float) / self.u_max

    def __call__(self, x: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Force [N] at displacement x (unused), velocity v [m/s] and voltage u [V]."""
        return self.c(u) * v + self.fy(u) * np.tanh(v / self.v0)


ForceLaw = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
DamperLike = Union[str, Mapping[str, Any], Any]


def _pairs(amplitude: float | Sequence[float], frequency: float | Sequence[float]) -> list[tuple[float, float]]:
    a = np.atleast_1d(np.asarray(amplitude, dtype=float))
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if a.size != f.size and a.size != 1 and f.size != 1:
        raise ValueError(f"amplitude ({a.size} values) and frequency ({f.size} values) must pair up")
    a, f = np.broadcast_arrays(a, f)
    if not (np.isfinite(a).all() and np.isfinite(f).all() and (f > 0).all()):
        raise ValueError("amplitude and frequency must be finite, frequency > 0")
    return list(zip(a.tolist(), f.tolist()))


def synthesize(source: DamperLike | ForceLaw, voltages: float | Sequence[float], *,
               amplitude: float | Sequence[float] = 0.01, frequency: float | Sequence[float] = 2.0,
               cycles: float = 3.0, dt: float = 1e-3, displacement: Callable[[np.ndarray], np.ndarray] | None = None,
               duration: float | None = None, noise: float = 0.0,
               rng: np.random.Generator | int | None = None, substeps: int = 10) -> list[Record]:
    """Synthetic records: one per (stroke, voltage), strokes first.

    ``source`` is a damper (name, params object or mapping; the force comes from
    :func:`qcar_env.dampers.response`) or a force law ``f(x, v, u) -> F`` evaluated on the sampled
    displacement with its central-difference velocity (e.g. :class:`BinghamTarget`). The stroke is
    x = amplitude sin(2π frequency t) over ``cycles`` cycles (amplitude and frequency paired
    element-wise), or ``displacement(t)`` over ``duration`` seconds. ``noise`` adds Gaussian noise of
    standard deviation noise × the record's RMS force, drawn from ``rng`` (a Generator or a seed).
    """
    us = [float(u) for u in np.atleast_1d(np.asarray(voltages, dtype=float))]
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    if noise < 0:
        raise ValueError(f"noise must be >= 0, got {noise!r}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    strokes: list[tuple[str, np.ndarray, np.ndarray]] = []
    if displacement is not None:
        if duration is None or not duration > 0:
            raise ValueError("a displacement function needs a duration > 0")
        t = np.arange(int(round(duration / dt)) + 1) * dt
        strokes.append(("custom", t, np.asarray(displacement(t), dtype=float)))
    else:
        for a, f in _pairs(amplitude, frequency):
            t = np.arange(int(round(cycles / (f * dt))) + 1) * dt
            strokes.append((f"{f:g}Hz_{a * 1e3:.3g}mm", t, a * np.sin(2.0 * np.pi * f * t)))
    law = source if callable(source) else None
    damper = None if law is not None else make_damper(source)
    out = []
    for label, t, x in strokes:
        v = np.gradient(x, dt)
        for u in us:
            uu = np.full(x.shape, u)
            force = law(x, v, uu) if law is not None else response(damper, x, uu, dt, substeps)
            force = np.asarray(force, dtype=float)
            if noise > 0:
                force = force + noise * np.sqrt(np.mean(force ** 2)) * gen.standard_normal(force.shape)
            out.append(Record(t, x, uu, force, name=f"{label}_{u:g}V"))
    return out
