"""Ego vehicle model: parameters, state and a kinematic bicycle with actuator limits.

Conventions (used by the controller and the SUMO bridge too):

- world frame: x east, y north [m]; ``yaw`` counterclockwise from +x [rad], wrapped
  to [-pi, pi];
- local (vehicle) frame: origin at the centre of gravity (CG), x forward, y left;
- ``speed`` is the magnitude of the CG velocity [m/s], never negative (no reversing); the
  CG velocity points at ``yaw + beta``, where ``beta`` is the slip angle of the kinematic
  bicycle, ``tan(beta) = cg_to_rear / wheelbase * tan(steer)``.

Everything here runs once per 0.1 s env step, so it uses ``math`` on floats only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Protocol

from sumo_rl_drive.errors import ConfigError

__all__ = ["KinematicBicycle", "VehicleModel", "VehicleParams", "VehicleState"]

_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


#: What a road vehicle can be [m, m, m, m, rad/s, m/s², m/s², m/s³, m/s]: beyond these a
#: value is a typo, not a car (a 1e6 m ego would cover the whole ring).
_UPPER_BOUNDS = {
    "length": 25.0,
    "width": 4.0,
    "wheelbase": 20.0,
    "cg_to_rear": 20.0,
    "max_steer_rate": 10.0,
    "max_accel": 30.0,
    "max_decel": 30.0,
    "max_jerk": 1000.0,
    "max_speed": 120.0,
    "friction_mu": 3.0,
}

G = 9.81
"""Standard gravity [m/s²]."""


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the ego car; defaults: a mid-size passenger car.

    Raises:
        ConfigError: a field is not a finite positive number or above what a road vehicle
            can be (``_UPPER_BOUNDS``), ``cg_to_rear`` is not inside
            the wheelbase, ``wheelbase`` exceeds ``length`` or ``max_steer`` is not below
            pi/2. The message names the field.
    """

    length: float = 4.8
    """Body length, bumper to bumper [m]."""
    width: float = 1.8
    """Body width [m]."""
    wheelbase: float = 2.7
    """Distance between the front and the rear axle [m]; less than ``length``."""
    cg_to_rear: float = 1.35
    """Distance from the centre of gravity to the rear axle [m]; in (0, wheelbase)."""
    max_steer: float = 0.6
    """Road-wheel angle limit, either side [rad]; below pi/2."""
    max_steer_rate: float = 0.7
    """Steering rate limit of the road wheels [rad/s]."""
    max_accel: float = 4.0
    """Traction limit [m/s²]."""
    max_decel: float = 9.0
    """Braking limit, given as a positive number [m/s²]."""
    max_jerk: float = 30.0
    """Rate limit of the longitudinal acceleration (actuator lag) [m/s³]."""
    max_speed: float = 70.0
    """Top speed [m/s]."""
    friction_mu: float | None = None
    """Tyre-road friction coefficient μ: the friction circle caps the car's total
    acceleration at ``μ·g`` (longitudinal first, the lateral gets what is left; a car that
    asks for more slides wide on a larger circle). None: no tyre limit (the highway's
    default, where the actuator limits bind first); circuits use 1.0 (dry asphalt)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "friction_mu" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"VehicleParams.{f.name}: expected a number, got {type(value).__name__} "
                    f"{value!r}"
                )
            if not math.isfinite(value) or value <= 0.0:
                raise ConfigError(
                    f"VehicleParams.{f.name}: must be a finite number > 0, got {value!r}"
                )
            if value > _UPPER_BOUNDS.get(f.name, math.inf):
                raise ConfigError(
                    f"VehicleParams.{f.name}: at most {_UPPER_BOUNDS[f.name]:g} for a road "
                    f"vehicle, got {value!r}"
                )
        if self.cg_to_rear >= self.wheelbase:
            raise ConfigError(
                f"VehicleParams.cg_to_rear: must be less than wheelbase ({self.wheelbase!r} m), "
                f"got {self.cg_to_rear!r}"
            )
        if self.wheelbase >= self.length:
            raise ConfigError(
                f"VehicleParams.wheelbase: must be less than length ({self.length!r} m), "
                f"got {self.wheelbase!r}"
            )
        if self.max_steer >= _HALF_PI:
            raise ConfigError(
                f"VehicleParams.max_steer: must be less than pi/2 rad, got {self.max_steer!r}"
            )

    @property
    def cg_ratio(self) -> float:
        """``cg_to_rear / wheelbase`` [-]: scales tan(steer) into tan(slip angle)."""
        return self.cg_to_rear / self.wheelbase

    @property
    def cg_to_front(self) -> float:
        """Distance from the CG forward to the front bumper [m], with the axles centred in
        the body (equal overhangs). SUMO's ``moveToXY`` places the front bumper; with the
        defaults the CG is the body centre and this is ``length / 2``."""
        return 0.5 * (self.length + self.wheelbase) - self.cg_to_rear


@dataclass(slots=True)
class VehicleState:
    """Kinematic state of the ego car (mutable, but models return a new one each step).

    ``cg_ratio`` ties the state to its car's geometry so that the slip-angle properties
    need no parameters; models and :class:`~sumo_rl_drive.vehicle.controller.EgoVehicle`
    set it from :attr:`VehicleParams.cg_ratio`.
    """

    x: float
    """CG position, world frame [m]."""
    y: float
    """CG position, world frame [m]."""
    yaw: float
    """Heading, counterclockwise from +x [rad]."""
    speed: float
    """Magnitude of the CG velocity [m/s], >= 0."""
    steer: float = 0.0
    """Current road-wheel angle, positive to the left [rad]."""
    accel: float = 0.0
    """Current longitudinal acceleration (rate of change of ``speed``) [m/s²]."""
    cg_ratio: float = 0.5
    """``cg_to_rear / wheelbase`` of the car this state belongs to [-]."""

    @property
    def beta(self) -> float:
        """Slip angle of the CG velocity against the heading [rad], positive to the left."""
        return math.atan(self.cg_ratio * math.tan(self.steer))

    @property
    def v_x(self) -> float:
        """Forward component of the CG velocity in the local frame [m/s]."""
        return self.speed * math.cos(self.beta)

    @property
    def v_y(self) -> float:
        """Leftward component of the CG velocity in the local frame [m/s]."""
        return self.speed * math.sin(self.beta)

    @property
    def velocity(self) -> tuple[float, float]:
        """``(v_x, v_y)`` [m/s] with one slip-angle computation for both (the same values)."""
        beta = math.atan(self.cg_ratio * math.tan(self.steer))
        return self.speed * math.cos(beta), self.speed * math.sin(beta)


class VehicleModel(Protocol):
    """What the ego needs from a car model; implement this to plug in another car."""

    params: VehicleParams

    def step(
        self, state: VehicleState, accel_cmd: float, steer_cmd: float, dt: float
    ) -> VehicleState:
        """Advance ``state`` by ``dt`` [s] under the commanded acceleration [m/s²] and
        road-wheel angle [rad]; returns a new state and leaves ``state`` unchanged."""
        ...


def _rate_limit(current: float, target: float, max_delta: float) -> tuple[float, float]:
    """Move ``current`` towards ``target`` by at most ``max_delta`` (> 0).

    Returns ``(new, mean)``: the value at the end of the step and its mean over the step,
    exact for an actuator that moves at its full rate until it reaches the target.
    """
    delta = target - current
    if delta > max_delta:
        delta = max_delta
    elif delta < -max_delta:
        delta = -max_delta
    # the ramp lasts |delta| / max_delta of the step, then the value holds
    mean = current + delta * (1.0 - 0.5 * abs(delta) / max_delta)
    return current + delta, mean


def _grip_limited(kappa: float, v: float, accel: float, grip: float) -> float:
    """The path curvature the tyres can hold at speed ``v`` while accelerating at
    ``accel`` (friction circle of radius ``grip`` [m/s²]): ``kappa`` or, if ``v²·kappa``
    exceeds the lateral grip left, the curvature of that grip (the car slides wide)."""
    lateral = math.sqrt(max(grip * grip - accel * accel, 0.0))
    if v * v * abs(kappa) <= lateral:
        return kappa
    return math.copysign(lateral / (v * v), kappa)


class KinematicBicycle:
    """Kinematic bicycle at the CG with actuator limits.

    Each step:

    1. actuators: the steer command is clipped to ±``max_steer`` and the road-wheel angle
       moves towards it at most ``max_steer_rate``; the acceleration command is clipped to
       [-``max_decel``, ``max_accel``] and the acceleration moves towards it at most
       ``max_jerk``;
    2. speed: ``v += mean(accel)·dt``, clipped to [0, ``max_speed``] (no reversing; if the
       car stops within the step it travels ``v²/(2·|a|)``). While the speed is held at a
       limit the acceleration state is set to 0 (a stopped car does not keep decelerating);
    3. pose: with the step means of steer and slip angle ``beta`` the CG path has constant
       curvature ``kappa = sin(beta)/cg_to_rear = cos(beta)·tan(steer)/wheelbase`` (with
       ``friction_mu``, at most what the grip left after step 2's acceleration holds at
       the step's mean speed, ``v²·kappa ≤ √((μg)² − a²)``, and ``|a| ≤ μg``); the CG
       moves along that exact arc of length ``s`` (chord ``s·sinc(s·kappa/2)`` at the
       course angle ``yaw + beta + s·kappa/2``) and the heading turns by ``s·kappa``.

    With steer and speed constant the step is exact, so a constant-steer circle closes.
    """

    __slots__ = ("params", "_lr", "_ratio", "_max_steer", "_accel_lo", "_accel_hi", "_grip")

    def __init__(self, params: VehicleParams = VehicleParams()) -> None:
        self.params: VehicleParams = params
        p = self.params
        self._lr = p.cg_to_rear
        self._ratio = p.cg_ratio
        self._max_steer = p.max_steer
        self._accel_lo = -p.max_decel
        self._accel_hi = p.max_accel
        self._grip = None if p.friction_mu is None else p.friction_mu * G  # [m/s²]

    def step(
        self, state: VehicleState, accel_cmd: float, steer_cmd: float, dt: float
    ) -> VehicleState:
        """Advance ``state`` by ``dt`` [s] under ``accel_cmd`` [m/s²] and ``steer_cmd`` [rad].

        Returns a new :class:`VehicleState`; ``state`` is not modified.
        """
        p = self.params
        # 1. actuators
        max_steer = self._max_steer
        if steer_cmd > max_steer:
            steer_cmd = max_steer
        elif steer_cmd < -max_steer:
            steer_cmd = -max_steer
        steer, steer_mean = _rate_limit(state.steer, steer_cmd, p.max_steer_rate * dt)
        if accel_cmd > self._accel_hi:
            accel_cmd = self._accel_hi
        elif accel_cmd < self._accel_lo:
            accel_cmd = self._accel_lo
        accel, accel_mean = _rate_limit(state.accel, accel_cmd, p.max_jerk * dt)
        grip = self._grip
        if grip is not None and abs(accel_mean) > grip:  # the tyres' longitudinal share
            accel_mean = math.copysign(grip, accel_mean)
            accel = math.copysign(min(abs(accel), grip), accel)

        # 2. speed and distance travelled
        v0 = state.speed
        v1 = v0 + accel_mean * dt
        if v1 <= 0.0:
            # stops within the step (or stays stopped)
            dist = 0.5 * v0 * v0 / -accel_mean if accel_mean < 0.0 else 0.0
            v1 = 0.0
            if accel < 0.0:
                accel = 0.0
        else:
            if v1 >= p.max_speed:
                v1 = p.max_speed
                if accel > 0.0:
                    accel = 0.0
            dist = 0.5 * (v0 + v1) * dt

        # 3. pose along an arc of constant curvature
        yaw = state.yaw
        x = state.x
        y = state.y
        if dist > 0.0:
            beta = math.atan(self._ratio * math.tan(steer_mean))
            if grip is None:  # (in this order: the recorded rollouts replay to the bit)
                half_turn = 0.5 * dist * math.sin(beta) / self._lr
            else:  # the path the wheels ask for, as far as the tyres hold it [1/m]
                kappa = _grip_limited(math.sin(beta) / self._lr, 0.5 * (v0 + v1), accel_mean, grip)
                half_turn = 0.5 * dist * kappa
            if abs(half_turn) > 1e-9:
                chord = dist * math.sin(half_turn) / half_turn
            else:
                chord = dist
            course = yaw + beta + half_turn
            x += chord * math.cos(course)
            y += chord * math.sin(course)
            yaw = math.remainder(yaw + 2.0 * half_turn, _TWO_PI)
        return VehicleState(x, y, yaw, v1, steer, accel, self._ratio)
