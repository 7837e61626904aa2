"""Tracking controller and the ego vehicle (controller + model), docs/design.md, One step.

The policy asks for an acceleration ``(a_x, a_y)`` [m/s²] in the ego's local frame
(x forward, y left, origin at the CG). :class:`TrackingController` turns it into an
acceleration command [m/s²] and a road-wheel angle command [rad] for a
:class:`~sumo_rl_drive.vehicle.model.VehicleModel`; :class:`EgoVehicle` runs both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.vehicle.model import KinematicBicycle, VehicleModel, VehicleParams, VehicleState

__all__ = ["ControllerParams", "EgoVehicle", "TrackingController"]

MIN_TARGET_AHEAD = 1e-3
"""Below this distance ahead [m] (e.g. standing still) the target point gives no usable
direction and the steer command is 0 [rad]."""


@dataclass(frozen=True)
class ControllerParams:
    """Gains and horizon of :class:`TrackingController`.

    Raises:
        ConfigError: a field is not a finite number, ``lookahead`` or ``max_speed_error``
            is not > 0, or a gain or ``integral_limit`` is negative. The message names the
            field.
    """

    lookahead: float = 0.1
    """Horizon T of the target point [s] (paper §4.1: 0.1 s)."""
    kp: float = 2.0
    """Proportional gain on the speed error [1/s]."""
    ki: float = 0.2
    """Integral gain on the speed error [1/s²]."""
    kd: float = 0.0
    """Derivative gain on the speed error [-]."""
    integral_limit: float = 2.0
    """Bound on the integrated speed error, either sign [m] (anti-windup; besides, the
    integral holds while the output is saturated)."""
    max_speed_error: float = 2.0
    """Bound on reference speed minus actual speed, either sign [m/s]: a reference the car
    cannot follow is dragged along instead of winding up."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"ControllerParams.{f.name}: expected a number, got "
                    f"{type(value).__name__} {value!r}"
                )
            if not math.isfinite(value):
                raise ConfigError(f"ControllerParams.{f.name}: must be finite, got {value!r}")
            strictly_positive = f.name in ("lookahead", "max_speed_error")
            if value < 0.0 or (strictly_positive and value == 0.0):
                bound = "> 0" if strictly_positive else ">= 0"
                raise ConfigError(f"ControllerParams.{f.name}: must be {bound}, got {value!r}")


class TrackingController:
    """Turns the policy's local-frame acceleration ``(a_x, a_y)`` [m/s²] into
    ``(accel_cmd [m/s²], steer_cmd [rad])``.

    Steering (lateral). The target point is where uniformly accelerated motion from the
    CG leads after T = ``lookahead`` (paper §4.1, local frame at the CG)::

        x* = v_x·T + a_x·T²/2,    y* = v_y·T + a_y·T²/2

    The CG moves along its velocity, which points at the slip angle ``beta`` off the
    heading, so the arc is taken tangent to the CG velocity: with ``(x', y')`` the target
    rotated by ``-beta`` into the velocity frame, the arc through the CG and the target
    has curvature ``kappa = 2·y' / (x'² + y'²)``. (Tangent to the heading instead, the
    ``v_y·T`` term would be counted as a lateral offset still to make up, and the turn
    would come out about twice too tight at highway speed.) The kinematic bicycle
    follows a CG curvature ``kappa`` with ``sin(beta) = cg_to_rear·kappa``, i.e.::

        steer = atan(wheelbase·kappa / sqrt(1 - (cg_to_rear·kappa)²))

    which is ``atan(wheelbase·kappa)`` to first order; ``|cg_to_rear·kappa| >= 1`` (or
    beyond ``max_steer``) gives full lock. With no target ahead (x' below
    :data:`MIN_TARGET_AHEAD`, e.g. standing still) the steer command is 0. In steady
    state ``kappa ≈ a_y / v²``, so ``a_y`` is the lateral acceleration of the CG.

    Throttle/brake (longitudinal). ``a_x`` is taken as the rate of change of the speed.
    The controller integrates a reference speed ``v_ref += a_x·dt`` (``a_x`` clipped to
    the car's limits, ``v_ref`` to [0, ``max_speed``] and to within ``max_speed_error``
    of the speed; ``v_ref`` starts at the speed on the first command after a reset) and
    outputs::

        accel_cmd = a_x + kp·e + ki·∫e dt + kd·de/dt,    e = v_ref - v

    clipped to [-``max_decel``, ``max_accel``]: the feedforward makes the car accelerate
    at ≈ ``a_x`` at once and the PID removes the speed lost to actuator lag, so the speed
    follows ``v0 + ∫a_x dt``; with ``a_x = 0`` it holds the speed. The PID state (reference
    speed, integral, previous error) lives here; :meth:`reset` clears it.
    """

    __slots__ = (
        "vehicle",
        "params",
        "_horizon",
        "_half_t2",
        "_lr",
        "_wheelbase",
        "_ratio",
        "_max_steer",
        "_accel_lo",
        "_accel_hi",
        "_max_speed",
        "_v_ref",
        "_integral",
        "_prev_error",
    )

    def __init__(
        self, vehicle: VehicleParams, params: ControllerParams = ControllerParams()
    ) -> None:
        self.vehicle = vehicle
        self.params = params
        t = self.params.lookahead
        self._horizon = t
        self._half_t2 = 0.5 * t * t
        self._lr = vehicle.cg_to_rear
        self._wheelbase = vehicle.wheelbase
        self._ratio = vehicle.cg_ratio
        self._max_steer = vehicle.max_steer
        self._accel_lo = -vehicle.max_decel
        self._accel_hi = vehicle.max_accel
        self._max_speed = vehicle.max_speed
        self._v_ref: float | None = None
        self._integral = 0.0
        self._prev_error: float | None = None

    def reset(self) -> None:
        """Clear the PID state: reference speed, integral and previous error."""
        self._v_ref = None
        self._integral = 0.0
        self._prev_error = None

    @property
    def reference_speed(self) -> float | None:
        """Reference speed the PID tracks [m/s]; None until the first command after reset."""
        return self._v_ref

    @property
    def integral(self) -> float:
        """Integrated speed error [m]."""
        return self._integral

    def steer_command(self, state: VehicleState, a_x: float, a_y: float) -> float:
        """Road-wheel angle [rad] that puts the CG on the arc to the target point."""
        v = state.speed
        # slip angle of this car (not state.cg_ratio: the state may come from elsewhere)
        beta = math.atan(self._ratio * math.tan(state.steer))
        cb = math.cos(beta)
        sb = math.sin(beta)
        # target in the velocity frame: the v_y·T term of y* cancels against the rotation
        x_t = v * self._horizon + (a_x * cb + a_y * sb) * self._half_t2
        if x_t < MIN_TARGET_AHEAD:
            return 0.0
        y_t = (a_y * cb - a_x * sb) * self._half_t2
        kappa = 2.0 * y_t / (x_t * x_t + y_t * y_t)
        s = self._lr * kappa
        if s >= 1.0:
            return self._max_steer
        if s <= -1.0:
            return -self._max_steer
        steer = math.atan(self._wheelbase * kappa / math.sqrt(1.0 - s * s))
        if steer > self._max_steer:
            return self._max_steer
        if steer < -self._max_steer:
            return -self._max_steer
        return steer

    def accel_command(self, speed: float, a_x: float, dt: float) -> float:
        """Acceleration command [m/s²]: feedforward ``a_x`` plus PID on the speed error."""
        a_ff = a_x
        if a_ff > self._accel_hi:
            a_ff = self._accel_hi
        elif a_ff < self._accel_lo:
            a_ff = self._accel_lo
        v_ref = self._v_ref if self._v_ref is not None else speed
        band = self.params.max_speed_error
        error = v_ref - speed
        if error > band:
            error = band
        elif error < -band:
            error = -band
        p = self.params
        integral = self._integral + error * dt
        limit = p.integral_limit
        if integral > limit:
            integral = limit
        elif integral < -limit:
            integral = -limit
        derivative = (error - self._prev_error) / dt if self._prev_error is not None else 0.0
        cmd = a_ff + p.kp * error + p.ki * integral + p.kd * derivative
        # anti-windup: no integration while the output is saturated in the error's direction
        if not ((cmd > self._accel_hi and error > 0.0) or (cmd < self._accel_lo and error < 0.0)):
            self._integral = integral
        self._prev_error = error
        # advance the reference for the next step (error was clipped: v_ref stays in band)
        v_ref = speed + error + a_ff * dt
        if v_ref < 0.0:
            v_ref = 0.0
        elif v_ref > self._max_speed:
            v_ref = self._max_speed
        self._v_ref = v_ref
        if cmd > self._accel_hi:
            return self._accel_hi
        if cmd < self._accel_lo:
            return self._accel_lo
        return cmd

    def command(
        self, state: VehicleState, a_x: float, a_y: float, dt: float
    ) -> tuple[float, float]:
        """One control step of ``dt`` [s] from ``state`` towards ``(a_x, a_y)`` [m/s²].

        Returns ``(accel_cmd [m/s²], steer_cmd [rad])``, both within the car's limits.

        Raises:
            ValueError: ``a_x`` or ``a_y`` is not finite, or ``dt`` is not > 0.
        """
        if not (math.isfinite(a_x) and math.isfinite(a_y)):
            raise ValueError(f"acceleration request must be finite, got ({a_x!r}, {a_y!r})")
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        return self.accel_command(state.speed, a_x, dt), self.steer_command(state, a_x, a_y)


def _check_state(state: VehicleState, params: VehicleParams) -> None:
    """Raise ConfigError naming the first field of ``state`` that ``params`` rule out."""
    for name in ("x", "y", "yaw", "speed", "steer", "accel"):
        value = getattr(state, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"VehicleState.{name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"VehicleState.{name}: must be finite, got {value!r}")
    if not 0.0 <= state.speed <= params.max_speed:
        raise ConfigError(
            f"VehicleState.speed: must be in [0, {params.max_speed}] m/s, got {state.speed!r}"
        )
    if abs(state.steer) > params.max_steer:
        raise ConfigError(
            f"VehicleState.steer: must be within ±{params.max_steer} rad, got {state.steer!r}"
        )
    if not -params.max_decel <= state.accel <= params.max_accel:
        raise ConfigError(
            f"VehicleState.accel: must be in [{-params.max_decel}, {params.max_accel}] m/s², "
            f"got {state.accel!r}"
        )


class EgoVehicle:
    """Controller + model together: ``step(a_x, a_y, dt) -> VehicleState``.

    Holds the current ``state``; :meth:`reset` puts the car at a new state and clears
    the controller. The model defaults to a :class:`KinematicBicycle` with default
    :class:`VehicleParams`; the controller uses the model's ``params``.
    """

    __slots__ = ("model", "controller", "state")

    def __init__(
        self,
        model: VehicleModel | None = None,
        controller_params: ControllerParams = ControllerParams(),
        state: VehicleState | None = None,
    ) -> None:
        """``state`` defaults to standing still at the origin, heading +x."""
        self.model: VehicleModel = model if model is not None else KinematicBicycle()
        self.controller = TrackingController(self.model.params, controller_params)
        self.state: VehicleState = self._adopt(
            state if state is not None else VehicleState(0.0, 0.0, 0.0, 0.0)
        )

    @property
    def params(self) -> VehicleParams:
        """The car's physical parameters."""
        return self.model.params

    def reset(self, state: VehicleState) -> None:
        """Put the car at ``state`` (a copy, with ``cg_ratio`` set to this car's) and
        clear the controller.

        Raises:
            ConfigError: a field of ``state`` is not finite or outside the car's limits.
        """
        self.state = self._adopt(state)
        self.controller.reset()

    def _adopt(self, state: VehicleState) -> VehicleState:
        """Check ``state`` against this car and return a copy with its ``cg_ratio``."""
        params = self.model.params
        _check_state(state, params)
        return replace(state, cg_ratio=params.cg_ratio)

    def step(self, a_x: float, a_y: float, dt: float) -> VehicleState:
        """Advance ``dt`` [s] under the local-frame acceleration request ``(a_x, a_y)``
        [m/s²]; returns (and holds) the new state."""
        accel_cmd, steer_cmd = self.controller.command(self.state, a_x, a_y, dt)
        self.state = self.model.step(self.state, accel_cmd, steer_cmd, dt)
        return self.state
