"""The ego car: its vehicle model (kinematic bicycle by default) and tracking controller.

Pure Python on floats, no SUMO: the env calls :meth:`EgoVehicle.step` every 0.1 s and
writes the resulting pose into SUMO.
"""

from __future__ import annotations

from sumo_rl_drive.vehicle.controller import (
    MIN_TARGET_AHEAD,
    ControllerParams,
    EgoVehicle,
    TrackingController,
)
from sumo_rl_drive.vehicle.model import (
    KinematicBicycle,
    VehicleModel,
    VehicleParams,
    VehicleState,
)

__all__ = [
    "MIN_TARGET_AHEAD",
    "ControllerParams",
    "EgoVehicle",
    "KinematicBicycle",
    "TrackingController",
    "VehicleModel",
    "VehicleParams",
    "VehicleState",
]
