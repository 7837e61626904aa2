"""Kinematic bicycle on physics alone: values derived by hand, no SUMO."""

from __future__ import annotations

import math

import pytest

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.vehicle.model import KinematicBicycle, VehicleParams, VehicleState

DT = 0.1  # [s]
P = VehicleParams()


def _state(speed: float, **kw: float) -> VehicleState:
    return VehicleState(0.0, 0.0, 0.0, speed, cg_ratio=P.cg_ratio, **kw)


# --- parameters -------------------------------------------------------------------------


def test_default_params_are_valid_and_cg_ratio() -> None:
    assert P.cg_ratio == pytest.approx(1.35 / 2.7)
    assert P.cg_to_front == pytest.approx(2.4)  # overhangs 1.05 m, CG mid-wheelbase
    assert VehicleParams(cg_to_rear=1.0).cg_to_front == pytest.approx(1.05 + 2.7 - 1.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("length", -4.8),
        ("width", 0.0),
        ("wheelbase", float("nan")),
        ("max_steer_rate", float("inf")),
        ("max_decel", -9.0),
        ("max_jerk", "30"),
        ("max_speed", True),
        ("cg_to_rear", 2.7),  # not inside the wheelbase
        ("wheelbase", 5.0),  # longer than the car
        ("max_steer", 1.6),  # beyond pi/2
    ],
)
def test_params_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=rf"VehicleParams\.{field}\b"):
        VehicleParams(**{field: value})  # type: ignore[arg-type]


# --- state ------------------------------------------------------------------------------


@pytest.mark.parametrize("steer", [-0.6, -0.1, 0.0, 0.05, 0.6])
def test_local_velocity_consistent_with_slip_angle(steer: float) -> None:
    s = _state(20.0, steer=steer)
    expected_beta = math.atan(P.cg_to_rear / P.wheelbase * math.tan(steer))
    assert s.beta == pytest.approx(expected_beta, abs=1e-15)
    assert math.hypot(s.v_x, s.v_y) == pytest.approx(20.0)
    assert math.atan2(s.v_y, s.v_x) == pytest.approx(expected_beta, abs=1e-15)
    assert s.v_x > 0.0
    assert math.copysign(1.0, s.v_y) == math.copysign(1.0, steer) or s.v_y == 0.0


def test_no_slip_without_steer() -> None:
    s = _state(20.0)
    assert (s.v_x, s.v_y, s.beta) == (20.0, 0.0, 0.0)


# --- longitudinal -----------------------------------------------------------------------


def test_constant_acceleration_is_integrated_exactly() -> None:
    # accel already at the command: no jerk limit, so x = v0·t + a·t²/2 exactly
    model = KinematicBicycle(P)
    s = _state(20.0, accel=2.0)
    for _ in range(50):
        s = model.step(s, 2.0, 0.0, DT)
    assert s.speed == pytest.approx(30.0, rel=1e-12)
    assert s.x == pytest.approx(20.0 * 5.0 + 0.5 * 2.0 * 25.0, rel=1e-12)
    assert (s.y, s.yaw, s.accel) == (0.0, 0.0, 2.0)


def test_jerk_limited_acceleration_step() -> None:
    # 0 -> 2 m/s² at 30 m/s³ takes 1/15 s of the 0.1 s step: Δv = 2·(0.1 - 1/30)
    s = KinematicBicycle(P).step(_state(20.0), 2.0, 0.0, DT)
    assert s.accel == 2.0
    assert s.speed == pytest.approx(20.0 + 2.0 * (0.1 - 1.0 / 30.0))
    # a larger jump is cut to max_jerk·dt = 3 m/s² per step
    s = KinematicBicycle(P).step(_state(20.0), -9.0, 0.0, DT)
    assert s.accel == pytest.approx(-3.0)
    assert s.speed == pytest.approx(20.0 - 0.5 * 3.0 * DT)


def test_acceleration_and_speed_limits() -> None:
    model = KinematicBicycle(P)
    s = _state(60.0)
    accels = []
    for _ in range(60):
        prev = s
        s = model.step(s, 100.0, 0.0, DT)
        accels.append(s.accel)
        assert s.accel <= P.max_accel
        assert s.accel - prev.accel <= P.max_jerk * DT + 1e-12
        assert s.speed <= P.max_speed
    assert max(accels) == P.max_accel
    assert s.speed == P.max_speed
    assert s.accel == 0.0  # held at top speed, no acceleration left


def test_braking_to_stop_does_not_reverse() -> None:
    model = KinematicBicycle(P)
    s = _state(10.0, accel=-5.0)
    xs = [s.x]
    for _ in range(40):
        s = model.step(s, -5.0, 0.0, DT)
        assert s.speed >= 0.0
        xs.append(s.x)
    assert s.speed == 0.0
    assert s.accel == 0.0  # a stopped car does not keep decelerating
    assert all(b >= a for a, b in zip(xs[:-1], xs[1:], strict=True))
    # constant deceleration from the start: stopping distance v²/(2a) = 10 m exactly
    assert s.x == pytest.approx(10.0, rel=1e-12)


# --- lateral ----------------------------------------------------------------------------


def test_steer_limit_and_rate_limit() -> None:
    model = KinematicBicycle(P)
    s = _state(5.0)
    steers = [s.steer]
    for _ in range(20):
        s = model.step(s, 0.0, 10.0, DT)
        steers.append(s.steer)
    rates = [abs(b - a) / DT for a, b in zip(steers[:-1], steers[1:], strict=True)]
    assert max(rates) == pytest.approx(P.max_steer_rate)
    assert all(r <= P.max_steer_rate + 1e-12 for r in rates)
    assert max(steers) == P.max_steer
    assert steers[-1] == P.max_steer
    s = model.step(s, 0.0, -10.0, DT)
    assert s.steer == pytest.approx(P.max_steer - P.max_steer_rate * DT)


@pytest.mark.parametrize("steer", [0.05, -0.2, 0.6])
def test_constant_steer_circle_closes(steer: float) -> None:
    speed = 10.0
    beta = math.atan(P.cg_ratio * math.tan(steer))
    radius = P.cg_to_rear / abs(math.sin(beta))  # CG circle
    period = 2.0 * math.pi * radius / speed
    n = 500
    dt = period / n
    model = KinematicBicycle(P)
    s0 = _state(speed, steer=steer)
    s = s0
    # centre of the CG circle: to the left of the CG velocity for steer > 0
    side = math.copysign(1.0, steer)
    cx = -side * radius * math.sin(beta)
    cy = side * radius * math.cos(beta)
    for _ in range(n):
        s = model.step(s, 0.0, steer, dt)
        assert math.hypot(s.x - cx, s.y - cy) == pytest.approx(radius, rel=1e-9)
    circumference = 2.0 * math.pi * radius
    assert math.hypot(s.x - s0.x, s.y - s0.y) < 0.01 * circumference
    assert math.hypot(s.x - s0.x, s.y - s0.y) < 1e-6  # the arc step is exact
    assert math.remainder(s.yaw - s0.yaw, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_yaw_stays_wrapped() -> None:
    model = KinematicBicycle(P)
    s = _state(10.0, steer=0.6)
    for _ in range(300):  # several turns on full lock
        s = model.step(s, 0.0, 0.6, DT)
        assert -math.pi <= s.yaw <= math.pi


@pytest.mark.parametrize("steer_cmd", [-0.6, 0.3, 5.0])
def test_standing_still_with_any_steer_stays_put(steer_cmd: float) -> None:
    model = KinematicBicycle(P)
    s = VehicleState(3.0, -4.0, 1.0, 0.0, cg_ratio=P.cg_ratio)
    for _ in range(30):
        s = model.step(s, 0.0, steer_cmd, DT)
    assert (s.x, s.y, s.yaw, s.speed) == (3.0, -4.0, 1.0, 0.0)
    assert s.steer == max(-P.max_steer, min(P.max_steer, steer_cmd))


def test_braking_at_standstill_stays_put() -> None:
    s = KinematicBicycle(P).step(_state(0.0), -9.0, 0.2, DT)
    assert (s.x, s.y, s.yaw, s.speed, s.accel) == (0.0, 0.0, 0.0, 0.0, 0.0)


def test_step_returns_a_new_state() -> None:
    s0 = _state(10.0)
    s1 = KinematicBicycle(P).step(s0, 1.0, 0.1, DT)
    assert s1 is not s0
    assert (s0.x, s0.speed, s0.steer, s0.accel) == (0.0, 10.0, 0.0, 0.0)
    assert s1.cg_ratio == P.cg_ratio
