"""What the registry knows of a damper model (``registry.MODELS``): its parameter dataclass, its
compiled right-hand side and the names of its packed row."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Callable, ClassVar

import numpy as np


@dataclass(frozen=True)
class DamperModel:
    """One damper model.

    Attributes:
        params: its frozen parameter dataclass, whose defaults are the published table, with the
            class attributes ``name``, ``n_states`` and ``v_max``.
        rhs: compiled ``rhs(p, x, v, u, s0, s1) -> (F_mr [N], ds0/dt, ds1/dt)`` of the packed row
            ``p`` at input displacement x [m], velocity v [m/s], applied voltage u [V] and internal
            states s0, s1 (``numba.njit(cache=True, inline="always")``).
        equations: where its equations come from (the paper's equation numbers, or a reference).
        row: the names of the packed row's entries after the model code (``p[1]``, ``p[2]``, ...),
            attributes of the dataclass (fields or properties); None for its fields in order.
        stage_map: compiled ``stage_map(p, s1_start, ds) -> s1``, for a model whose second state
            is stiff: its exact value after the relative path ds since the sub-step's start, used
            at every RK4 stage in place of integrating ds1/dt.
        specialisations: (parameter, value) pairs: a batch whose damper has that value, and does
            not randomise it, runs an integrator compiled with the value as a constant.
    """

    params: type
    rhs: Callable[..., Any]
    equations: str
    row: tuple[str, ...] | None = None
    stage_map: Callable[..., Any] | None = None
    specialisations: tuple[tuple[str, float], ...] = ()

    @property
    def name(self) -> str:
        return self.params.name

    @property
    def row_names(self) -> tuple[str, ...]:
        return self.row if self.row is not None else tuple(f.name for f in fields(self.params))


def slots(params: type, row: tuple[str, ...] | None = None) -> dict[str, int]:
    """Index in the packed row (after the code at 0) of each entry of a model's ``row`` (default:
    the dataclass's fields in order), for its ``rhs`` to read the row by name."""
    names = row if row is not None else tuple(f.name for f in fields(params))
    return {name: i + 1 for i, name in enumerate(names)}


class Packed:
    """Mixin of the parameter dataclasses: ``pack()``, the row the kernel reads. The registry
    gives each model's class its code and row names when it lists the model (``register``)."""

    packed_code: ClassVar[int] = -1
    packed_row: ClassVar[tuple[str, ...]] = ()

    def pack(self) -> np.ndarray:
        """[model code, the ``row`` entries by name] as float64."""
        cls = type(self)
        if cls.packed_code < 0:
            raise ValueError(f"{cls.__name__} is not a registered damper model's parameters (dampers/registry.py)")
        return np.array([cls.packed_code, *(getattr(self, n) for n in cls.packed_row)], dtype=np.float64)


def register(model: DamperModel, code: int) -> None:
    """Give the model's parameter class its packed row's code and entry names (``Packed.pack``)."""
    model.params.packed_code = code
    model.params.packed_row = model.row_names
