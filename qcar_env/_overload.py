"""What the registries' compiled dispatch (``numba.extending.overload`` chains) shares."""

from __future__ import annotations

from numba import types


def literal(value, what: str) -> int:
    """The value of a compile-time integer argument of an overload; TypeError for a run-time one."""
    if not isinstance(value, types.IntegerLiteral):
        raise TypeError(f"{what} must be a compile-time constant, got {value}")
    return value.literal_value
