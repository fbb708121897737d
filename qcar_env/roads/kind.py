"""What the registry knows of a road component kind (``registry.COMPONENTS``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping


@dataclass(frozen=True)
class RoadComponent:
    """One kind of road component: a road row holds two components, each ``[code, parameters...]``
    (``core.COMPONENT`` floats), and r(t) is their sum.

    Attributes:
        name: the kind's name (``registry.CODES``).
        parameters: the names of the component's parameters after its code (at most 7), in order.
        evaluate: compiled ``evaluate(R, o, t, t_seg) -> (r [m], r' [m/s])`` of the component at
            R[o:] at time t [s]; ``t_seg`` is the middle of the current RK4 sub-step (where a
            piecewise-linear road picks its segment). None only for the filtered noise.
        fill: compiled ``fill(R, o, k, h, n_sub, out, col, stride)`` adding (r, r') at the start,
            middle and end of sub-steps k .. k + n_sub - 1 to ``out`` (``core.fill_at``'s layout),
            where the kind has a faster way than ``evaluate`` at each stage time; None for that.
        window: compiled ``window(R, o) -> (t_lo, t_hi)``: the component adds nothing over a span
            of sub-steps that ends before t_lo or starts after t_hi; None for all times.
        filtered: the shaped-noise road that owns the kernel's road-filter state (ISO 8608
            ``filtered_noise``); its evaluation and fill are the kernel's own (one such kind).
        spec: default parameter values to make the kind a road spec kind of its own name
            (``{"kind": name, <parameter>: value}``; a parameter ``seed`` is drawn per episode
            when left out); None where ``spec.py`` builds the kind's components from its own
            spec kinds (the paper's roads, ISO 8608, the obstacles).
    """

    name: str
    parameters: tuple[str, ...]
    evaluate: Callable[..., Any] | None
    fill: Callable[..., Any] | None = None
    window: Callable[..., Any] | None = None
    filtered: bool = False
    spec: Mapping[str, float | None] | None = None
