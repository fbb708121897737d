"""Vehicle parameters: an immutable dataclass and named presets.

The quarter car of Eshkabilov's paper, eq. (1)-(2), Table 1 (preset ``"eshkabilov"``, the
default), and a passenger-car corner (preset ``"passenger"``) for controllers meant for a car.
All values are SI. States are taken about static equilibrium, so gravity appears only in the
static tyre load (tyre lift-off) and never in the equations of motion. The modes and the
frequency response of a vehicle come from the simulated model itself: ``qcar_env.linear``
(``modes(vehicle)``, ``transmissibility``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any, Mapping

from .checks import FLAG, NON_NEGATIVE, POSITIVE, Bound, check_fields, check_params

__all__ = ["VehicleParams", "VEHICLE_PRESETS", "VEHICLE_BOUNDS", "make_vehicle", "replace"]


@dataclass(frozen=True)
class VehicleParams:
    """Quarter-car parameters (paper eq. (1), Table 1).

    Attributes:
        m_s: sprung mass (quarter body) [kg].
        m_u: unsprung mass (half axle and one wheel) [kg].
        k_s: suspension stiffness [N/m].
        k_u: tyre stiffness [N/m].
        c_s: suspension damping of the passive suspension [N s/m]; in parallel with the MR
            damper too, unless ``c_s_semi_active`` is set (the paper's eq. (2) keeps c_s).
        c_s_semi_active: viscous damping left in parallel when an MR damper is fitted, i.e. when
            the MR damper replaces the passive one [N s/m]; None means c_s.
        c_u: tyre damping [N s/m].
        g: gravitational acceleration [m/s^2] (static tyre load only).
        tyre_lift_off: unilateral tyre contact: the contact force (m_s + m_u) g + k_u (r - z_u)
            + c_u (r' - z_u') is clipped at zero, so the wheel can leave the road.
        bump_stop_travel: suspension travel |z_s - z_u| from static equilibrium at which the
            end-stop springs engage [m]; ``math.inf`` for none.
        bump_stop_stiffness: stiffness of each end-stop spring beyond that travel [N/m].
    """

    m_s: float = 2500.0
    m_u: float = 320.0
    k_s: float = 80000.0
    k_u: float = 500000.0
    c_s: float = 320.0
    c_u: float = 15020.0
    c_s_semi_active: float | None = None
    g: float = 9.81
    tyre_lift_off: bool = False
    bump_stop_travel: float = math.inf
    bump_stop_stiffness: float = 0.0

    def __post_init__(self) -> None:
        check_params("VehicleParams", self, VEHICLE_BOUNDS)

    @property
    def static_load(self) -> float:
        """Static tyre load (m_s + m_u) g [N]."""
        return (self.m_s + self.m_u) * self.g

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


#: each field's valid values (``checks.value_of``)
VEHICLE_BOUNDS: dict[str, Bound | str] = {
    "m_s": POSITIVE, "m_u": POSITIVE, "k_s": POSITIVE, "k_u": POSITIVE, "c_s": NON_NEGATIVE, "c_u": NON_NEGATIVE,
    "c_s_semi_active": Bound(0.0, none=True), "g": NON_NEGATIVE, "tyre_lift_off": FLAG,
    "bump_stop_travel": Bound(0.0, strict=True, inf=True), "bump_stop_stiffness": NON_NEGATIVE,
}

#: Named presets. ``eshkabilov``: the paper's Table 1 (a 2500 kg quarter bus). ``passenger``:
#: a passenger-car corner (m_s 400 kg, m_u 50 kg, k_s 20 kN/m, k_t 250 kN/m, passive damper
#: c_s 1500 N s/m, no tyre damping; body 1.09 Hz, wheel hop 11.6 Hz), as used throughout
#: Savaresi et al. 2010, "Semi-Active Suspension Control Design for Vehicles", with tyre lift-off
#: and end stops at +-80 mm travel (stiffness 10 k_s). The MR damper replaces the passive damper
#: (c_s_semi_active = 0).
VEHICLE_PRESETS: dict[str, VehicleParams] = {
    "eshkabilov": VehicleParams(),
    "passenger": VehicleParams(
        m_s=400.0, m_u=50.0, k_s=20000.0, k_u=250000.0, c_s=1500.0, c_u=0.0, c_s_semi_active=0.0,
        tyre_lift_off=True, bump_stop_travel=0.08, bump_stop_stiffness=200000.0,
    ),
}


def make_vehicle(vehicle: str | VehicleParams | Mapping[str, Any] | None = None) -> VehicleParams:
    """A VehicleParams from a preset name, a params object, or a mapping.

    A mapping may hold ``preset`` plus field overrides, e.g. ``{"preset": "passenger", "m_s": 480}``.
    """
    if vehicle is None:
        return VEHICLE_PRESETS["eshkabilov"]
    if isinstance(vehicle, VehicleParams):
        return vehicle
    if isinstance(vehicle, str):
        if vehicle not in VEHICLE_PRESETS:
            raise ValueError(f"unknown vehicle preset {vehicle!r}; valid presets: {sorted(VEHICLE_PRESETS)}")
        return VEHICLE_PRESETS[vehicle]
    if isinstance(vehicle, Mapping):
        preset = vehicle.get("preset", "eshkabilov")
        if not (isinstance(preset, str) and preset in VEHICLE_PRESETS):
            raise ValueError(f"unknown vehicle.preset {preset!r}; valid presets: {sorted(VEHICLE_PRESETS)}")
        return replace(VEHICLE_PRESETS[preset], **check_fields("vehicle", vehicle, VEHICLE_BOUNDS, extra=("preset",)))
    raise ValueError(f"vehicle must be a preset name, VehicleParams or mapping, got {type(vehicle).__name__}")
