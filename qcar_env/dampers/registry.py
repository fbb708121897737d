"""The table of damper models. A model's code is its position in ``MODELS``; everything else
that knows the models (the name table, the packed rows, the compiled dispatch of ``core`` and the
integrator specialisations) is derived from it. Adding a model: its module, one line here, its
tests (docs/extending.md)."""

from __future__ import annotations

import numpy as np

from . import bingham, bouc_wen, dahl, lugre, passive, spencer, variable
from .model import DamperModel, register

#: every damper model, in code order
MODELS: tuple[DamperModel, ...] = (
    passive.MODEL,
    bingham.MODEL,
    dahl.MODEL,
    lugre.MODEL,
    bouc_wen.MODEL,
    spencer.MODEL,
    variable.MODEL,
)

#: name -> code
CODES: dict[str, int] = {m.name: code for code, m in enumerate(MODELS)}
#: name -> parameter class
PARAMS: dict[str, type] = {m.name: m.params for m in MODELS}
#: code of a specialisation: SPECIALISED * (k + 1) + code for a model's k-th ``specialisations`` entry
SPECIALISED = 100
#: the step kernel's specialisations: every model code, then the specialised variants
VARIANTS: tuple[int, ...] = tuple(range(len(MODELS))) + tuple(
    SPECIALISED * (k + 1) + code for code, m in enumerate(MODELS) for k in range(len(m.specialisations)))

if len({m.name for m in MODELS}) != len(MODELS) or len(MODELS) >= SPECIALISED:
    raise ValueError(f"damper registry: names must be unique and fewer than {SPECIALISED}; got "
                     f"{[m.name for m in MODELS]}")
for _code, _model in enumerate(MODELS):
    register(_model, _code)


def model_of(code: int) -> DamperModel:
    """The model of a code (a row's p[0]); an unknown code raises ValueError."""
    c = int(code)
    if not (0 <= c < len(MODELS) and c == code):
        raise ValueError(f"unknown damper model code {float(code):g}; valid codes: "
                         f"{ {i: m.name for i, m in enumerate(MODELS)} }")
    return MODELS[c]


def pack(params) -> np.ndarray:
    """The packed row of a parameter object: [code, its ``row`` entries by name]."""
    code = CODES.get(getattr(params, "name", None))
    if code is None or not isinstance(params, MODELS[code].params):
        raise ValueError(f"{type(params).__name__} is not a registered damper model's parameters; "
                         f"registered: {list(CODES)}")
    return params.pack()


def specialisation(variant: int) -> tuple[int, dict[int, float]]:
    """(model code, {row index: value fixed as a constant}) of a kernel variant (``VARIANTS``)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown damper specialisation {variant!r}; valid: {sorted(VARIANTS)}")
    code, k = variant % SPECIALISED, variant // SPECIALISED - 1
    if k < 0:
        return code, {}
    m = MODELS[code]
    name, value = m.specialisations[k]
    return code, {m.row_names.index(name) + 1: float(value)}


def variant(row: np.ndarray, randomized: tuple[str, ...] = ()) -> int:
    """The kernel specialisation for a batch whose damper rows are ``row`` (packed), with the
    parameters named in ``randomized`` varying per episode; an unknown model code raises."""
    code = int(row[0])
    m = model_of(row[0])
    for k, (name, value) in enumerate(m.specialisations):
        if name not in randomized and row[m.row_names.index(name) + 1] == value:
            return SPECIALISED * (k + 1) + code
    return code
