"""The table of road component kinds. A kind's code is 1 + its position in ``COMPONENTS`` (0 is
an empty component); the compiled dispatch of ``core`` (evaluation, stage-time fills, activity
windows) and the packing of road specs derive from it. Adding a kind: its functions in a module,
one line here (with ``spec`` defaults it is a road spec kind of its own name), its tests
(docs/extending.md)."""

from __future__ import annotations

import numpy as np

from . import iso8608, obstacles, paper
from .kind import RoadComponent

#: every road component kind, in code order (code = 1 + position)
COMPONENTS: tuple[RoadComponent, ...] = (
    RoadComponent("sine", ("amplitude", "frequency", "phase"), paper.sine_at, fill=paper.fill_sine),
    RoadComponent("step", ("height", "t0", "rise_time"), paper.step_at),
    RoadComponent("uniform_noise", ("scale", "sample_time", "seed"), paper.uniform_noise_at,
                  fill=paper.fill_uniform_noise),
    RoadComponent("gauss_noise", ("scale", "sample_time", "seed"), paper.gauss_noise_at, fill=paper.fill_gauss_noise),
    RoadComponent("iso_sinusoids", ("gd0", "speed", "n_waves", "n_lo", "n_hi", "seed"), iso8608.sinusoids_at),
    RoadComponent("iso_filtered", ("gd0", "speed", "n_cut", "seed"), None, filtered=True),
    RoadComponent("haversine", ("height", "length", "speed", "position"), obstacles.haversine_at,
                  fill=obstacles.fill_haversine, window=obstacles.active_window),
)

#: the code of an empty component
NONE = 0
#: name -> code
CODES: dict[str, int] = {c.name: 1 + i for i, c in enumerate(COMPONENTS)}
#: the code of the filtered noise (the kernel's road-filter state)
FILTERED: int = next(1 + i for i, c in enumerate(COMPONENTS) if c.filtered)

if (len(CODES) != len(COMPONENTS) or sum(c.filtered for c in COMPONENTS) != 1
        or any(c.evaluate is None and not c.filtered for c in COMPONENTS)
        or any(len(c.parameters) > 7 for c in COMPONENTS)):
    raise ValueError("road registry: names must be unique, exactly one kind filtered, every other kind with an "
                     "evaluate, at most 7 parameters each")


def component_of(code: float) -> RoadComponent | None:
    """The kind of a component code (None for an empty component); an unknown code raises."""
    c = int(code)
    if c == code and c == NONE:
        return None
    if not (c == code and 1 <= c <= len(COMPONENTS)):
        raise ValueError(f"unknown road component code {float(code):g}; valid codes: "
                         f"{ {0: 'none', **{v: k for k, v in CODES.items()}} }")
    return COMPONENTS[c - 1]


#: the spec kinds the table adds (name -> default parameters)
SPEC_KINDS: dict[str, dict[str, float | None]] = {c.name: dict(c.spec) for c in COMPONENTS if c.spec is not None}
if any(set(c.spec) != set(c.parameters) for c in COMPONENTS if c.spec is not None):
    raise ValueError("road registry: a kind's spec defaults must name exactly its parameters")


def component(name: str, **values: float) -> list[float]:
    """A component ``[code, parameters...]`` of kind ``name`` from its parameters by name."""
    if name not in CODES:
        raise ValueError(f"unknown road component kind {name!r}; valid kinds: {list(CODES)}")
    kind = COMPONENTS[CODES[name] - 1]
    if set(values) != set(kind.parameters):
        raise ValueError(f"road component {name!r} takes {list(kind.parameters)}, got {sorted(values)}")
    # (the values as given: ``spec.pack`` writes them into a float64 row, and the mixture programs
    # trace ``pack`` with stand-ins for drawn values)
    return [float(CODES[name]), *(values[p] for p in kind.parameters)]


def check_row(row: np.ndarray, width: int) -> None:
    """Raise ValueError unless every component code of a road row (components ``width`` apart) is known."""
    for o in range(0, row.shape[0], width):
        component_of(row[o])
