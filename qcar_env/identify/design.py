"""Design measures under sine strokes: :func:`equivalent_damping`, :func:`peak_force` and the
design tables (:func:`design_table`, :func:`design_markdown`)."""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..dampers import response
from .targets import DamperLike, ForceLaw


def _sine_force(source: DamperLike | ForceLaw, velocity: float, voltage: float, frequency: float, cycles: int,
                dt: float, substeps: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(x, F) over the last of ``cycles`` cycles of x = X sin(ωt), ωX = velocity, and X."""
    if not (velocity > 0 and frequency > 0 and cycles >= 1):
        raise ValueError("velocity and frequency must be > 0 and cycles >= 1")
    w = 2.0 * math.pi * frequency
    amp = velocity / w
    n_cyc = int(round(1.0 / (frequency * dt)))
    t = np.arange(cycles * n_cyc + 1) * dt
    x = amp * np.sin(w * t)
    u = np.full(x.shape, float(voltage))
    if callable(source):
        f = np.asarray(source(x, np.gradient(x, dt), u), dtype=float)
    else:
        f = response(source, x, u, dt, substeps)
    last = slice((cycles - 1) * n_cyc, cycles * n_cyc + 1)
    return x[last], f[last], amp


def equivalent_damping(source: DamperLike | ForceLaw, velocity: float, voltage: float, frequency: float = 1.5,
                       cycles: int = 3, dt: float = 1e-3, substeps: int = 10) -> float:
    """Energy-equivalent damping c_eq = E / (π ω X²) [N s/m] under the sine stroke x = X sin(ωt)
    with piston-speed amplitude ``velocity`` = ωX; E = ∮ F dx over the last of ``cycles`` cycles
    (trapezoidal). ``source`` is a damper (force from :func:`qcar_env.dampers.response`) or a force
    law f(x, v, u) such as :class:`BinghamTarget`."""
    x, f, amp = _sine_force(source, velocity, voltage, frequency, cycles, dt, substeps)
    energy = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    return energy / (math.pi * 2.0 * math.pi * frequency * amp ** 2)


def peak_force(source: DamperLike | ForceLaw, velocity: float, voltage: float, frequency: float = 1.5,
               cycles: int = 3, dt: float = 1e-3, substeps: int = 10) -> float:
    """Largest |F| [N] over the last cycle of the sine stroke of :func:`equivalent_damping`."""
    _, f, _ = _sine_force(source, velocity, voltage, frequency, cycles, dt, substeps)
    return float(np.max(np.abs(f)))


def design_table(sources: Mapping[str, DamperLike | ForceLaw], velocities: Sequence[float],
                 voltages: Sequence[float], frequency: float = 1.5, cycles: int = 3,
                 dt: float = 1e-3) -> dict[str, Any]:
    """c_eq [N s/m] and peak force [N] of each source (label -> damper or force law) per voltage and
    piston-speed amplitude: {label: {"c_eq": {u: [...]}, "peak": {u: [...]}}, "velocities", "voltages",
    "frequency"}."""
    out: dict[str, Any] = {"velocities": [float(v) for v in velocities], "voltages": [float(u) for u in voltages],
                           "frequency": float(frequency)}
    for label, src in sources.items():
        out[label] = {
            "c_eq": {float(u): [equivalent_damping(src, v, u, frequency, cycles, dt) for v in velocities]
                     for u in voltages},
            "peak": {float(u): [peak_force(src, v, u, frequency, cycles, dt) for v in velocities] for u in voltages},
        }
    return out


def design_markdown(table: Mapping[str, Any]) -> str:
    """A :func:`design_table` as Markdown (c_eq in N s/m, peak force in N)."""
    vs = table["velocities"]
    labels = [k for k in table if k not in ("velocities", "voltages", "frequency")]
    head = "| | voltage [V] | " + " | ".join(f"{v:g} m/s" for v in vs) + " |"
    lines = [f"Sine strokes at {table['frequency']:g} Hz, piston-speed amplitude V = ωX:", "", head,
             "|---|---|" + "---|" * len(vs)]
    for what, unit in (("c_eq", "c_eq [N s/m]"), ("peak", "peak force [N]")):
        for label in labels:
            for u in table["voltages"]:
                vals = table[label][what][float(u)]
                lines.append(f"| {unit}, {label} | {u:g} | " + " | ".join(f"{x:.0f}" for x in vals) + " |")
    return "\n".join(lines) + "\n"
