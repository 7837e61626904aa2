"""Tracking controller + kinematic bicycle on physics alone: expected values by hand."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.vehicle import (
    ControllerParams,
    EgoVehicle,
    KinematicBicycle,
    TrackingController,
    VehicleParams,
    VehicleState,
)

DT = 0.1  # [s]
P = VehicleParams()

Profile = Callable[[int], tuple[float, float]]


def _drive(
    speed: float, profile: Profile, steps: int, params: ControllerParams | None = None
) -> list[VehicleState]:
    """States (initial one first) of an ego driven by ``profile(step) -> (a_x, a_y)``."""
    ego = EgoVehicle(
        controller_params=params or ControllerParams(), state=VehicleState(0.0, 0.0, 0.0, speed)
    )
    states = [ego.state]
    for k in range(steps):
        states.append(ego.step(*profile(k), DT))
    return states


def _circumradius(a: VehicleState, b: VehicleState, c: VehicleState) -> float:
    ab = math.hypot(b.x - a.x, b.y - a.y)
    bc = math.hypot(c.x - b.x, c.y - b.y)
    ca = math.hypot(a.x - c.x, a.y - c.y)
    cross = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
    return ab * bc * ca / (2.0 * abs(cross))


# --- longitudinal -----------------------------------------------------------------------


def test_constant_acceleration_straight_line() -> None:
    # 20 m/s, a_x = 2 m/s² for 5 s: v = 20 + 2·5 = 30 m/s, x = 20·5 + 2·5²/2 = 125 m.
    # The jerk limit (0 -> 2 m/s² in 1/15 s) alone would lose a²/(2·j) = 0.067 m/s and
    # 0.33 m (see the feedforward-only test); the PID wins the speed back.
    s = _drive(20.0, lambda k: (2.0, 0.0), 50)[-1]
    assert s.speed == pytest.approx(30.0, rel=2e-3)
    assert s.x == pytest.approx(125.0, rel=2e-3)
    assert (s.y, s.yaw, s.steer) == (0.0, 0.0, 0.0)


def test_feedforward_only_lags_by_the_jerk_limit() -> None:
    # without PID the actuator ramp 0 -> a at jerk j (t_r = a/j) costs exactly
    # Δv = a·t_r/2 and Δx = a·t_r·t/2 - a·t_r²/6 (x(t) for a ramp then constant a)
    a, j, t = 2.0, P.max_jerk, 5.0
    t_r = a / j
    s = _drive(20.0, lambda k: (a, 0.0), 50, ControllerParams(kp=0.0, ki=0.0))[-1]
    assert s.speed == pytest.approx(30.0 - a * t_r / 2.0, rel=1e-9)
    assert s.x == pytest.approx(125.0 - a * t_r * t / 2.0 + a * t_r**2 / 6.0, rel=1e-4)
    with_pid = _drive(20.0, lambda k: (a, 0.0), 50)[-1]
    assert abs(with_pid.speed - 30.0) < 0.1 * abs(s.speed - 30.0)


def test_zero_command_holds_speed_and_heading_exactly() -> None:
    states = _drive(25.0, lambda k: (0.0, 0.0), 100)
    for s in states:
        assert (s.speed, s.yaw, s.y, s.steer, s.accel) == (25.0, 0.0, 0.0, 0.0, 0.0)
    assert states[-1].x == pytest.approx(250.0, rel=1e-12)


def test_braking_to_stop_does_not_reverse() -> None:
    # 10 m/s at a_x = -5 m/s²: stops after ≈ 2 s and v²/(2a) = 10 m (+ a little lag)
    states = _drive(10.0, lambda k: (-5.0, 0.0), 60)
    xs = [s.x for s in states]
    assert all(s.speed >= 0.0 for s in states)
    assert all(b >= a for a, b in zip(xs[:-1], xs[1:], strict=True))
    assert states[-1].speed == 0.0
    assert states[-1].x == pytest.approx(10.0, rel=0.05)
    assert states[-1].x == states[-20].x  # it stays stopped


def test_acceleration_request_beyond_the_car_is_clipped() -> None:
    ctrl = TrackingController(P)
    model = KinematicBicycle(P)
    state = VehicleState(0.0, 0.0, 0.0, 10.0)
    accels = []
    for _ in range(30):
        accel_cmd, _ = ctrl.command(state, 50.0, 0.0, DT)
        assert accel_cmd <= P.max_accel
        state = model.step(state, accel_cmd, 0.0, DT)
        accels.append(state.accel)
    assert max(accels) == P.max_accel
    assert accels[-1] == P.max_accel
    # the reference speed rises at max_accel, so it trails only by the jerk-limit lag
    # a²/(2j) = 0.27 m/s, and the saturated output does not wind the integral up
    assert ctrl.reference_speed is not None
    lag = P.max_accel**2 / (2.0 * P.max_jerk)
    assert ctrl.reference_speed - state.speed == pytest.approx(lag, rel=0.01)
    assert ctrl.integral == pytest.approx(0.0, abs=0.01)
    # when the request drops to 0 the speed settles without overshooting much
    v_top = state.speed + lag
    for _ in range(100):
        accel_cmd, _ = ctrl.command(state, 0.0, 0.0, DT)
        state = model.step(state, accel_cmd, 0.0, DT)
        assert state.speed <= v_top + 0.05
    assert state.speed == pytest.approx(v_top, abs=0.02)


# --- lateral ----------------------------------------------------------------------------


def test_steer_within_limit_and_rate_limit() -> None:
    states = _drive(3.0, lambda k: (0.0, 20.0), 20)
    steers = [s.steer for s in states]
    assert max(steers) == P.max_steer
    for a, b in zip(steers[:-1], steers[1:], strict=True):
        assert abs(b - a) <= P.max_steer_rate * DT + 1e-12


def test_steady_state_turn_radius() -> None:
    # 25 m/s with a_y = 3.125 m/s²: R = v²/a_y = 200 m
    states = _drive(25.0, lambda k: (0.0, 3.125), 150)
    last, prev = states[-1], states[-2]
    assert last.speed == pytest.approx(25.0, rel=1e-9)
    yaw_rate = math.remainder(last.yaw - prev.yaw, 2.0 * math.pi) / DT
    assert last.speed / yaw_rate == pytest.approx(200.0, rel=0.03)
    assert _circumradius(states[-41], states[-21], states[-1]) == pytest.approx(200.0, rel=0.03)
    # kinematic bicycle: steer ≈ atan(wheelbase / R)
    assert last.steer == pytest.approx(math.atan(P.wheelbase / 200.0), rel=0.03)


def test_lane_change_bang_bang() -> None:
    # a_y = +2 then -2 m/s² for 1 s each at 25 m/s. Point mass: y = a·t1²/2 + a·t1·t2 -
    # a·t2²/2 = 1 + 2 - 1 = 2 m with the lateral speed back at 0. The steer ramps add
    # about 1 % (the wheel takes 0.012 s to reach +δ and 0.025 s to swing to -δ).
    states = _drive(25.0, lambda k: (0.0, 2.0 if k < 10 else -2.0), 20)
    end = states[-1]
    assert end.y == pytest.approx(2.0, rel=0.05)
    assert abs(end.yaw) < 0.005  # 0.08 rad at the midpoint
    assert max(s.yaw for s in states) == pytest.approx(2.0 * 1.0 / 25.0, rel=0.05)
    assert end.x == pytest.approx(50.0, rel=2e-3)


def test_left_is_positive() -> None:
    left = _drive(20.0, lambda k: (0.0, 1.0), 10)[-1]
    right = _drive(20.0, lambda k: (0.0, -1.0), 10)[-1]
    assert left.y > 0.0 and left.yaw > 0.0 and left.steer > 0.0
    assert right.y == pytest.approx(-left.y) and right.yaw == pytest.approx(-left.yaw)


@pytest.mark.parametrize(("a_x", "a_y"), [(0.0, 0.0), (0.0, 3.0), (-9.0, -3.0), (0.0, -1e9)])
def test_standing_still_is_safe(a_x: float, a_y: float) -> None:
    ctrl = TrackingController(P)
    accel_cmd, steer_cmd = ctrl.command(VehicleState(0.0, 0.0, 0.0, 0.0), a_x, a_y, DT)
    assert steer_cmd == 0.0
    assert accel_cmd == pytest.approx(a_x)
    ego = EgoVehicle()
    for _ in range(10):
        s = ego.step(a_x, a_y, DT)
    assert (s.x, s.y, s.yaw, s.speed) == (0.0, 0.0, 0.0, 0.0)


def test_starts_from_standstill() -> None:
    s = _drive(0.0, lambda k: (2.0, 0.0), 30)[-1]
    assert s.speed == pytest.approx(6.0, rel=0.02)
    assert s.x == pytest.approx(9.0, rel=0.05)
    assert (s.y, s.yaw) == (0.0, 0.0)


# --- controller state, validation, pluggable model --------------------------------------


def test_reset_clears_pid_state() -> None:
    ctrl = TrackingController(P)
    fresh = TrackingController(P)
    state = VehicleState(0.0, 0.0, 0.0, 20.0)
    for _ in range(5):  # the car does not move: the error builds up
        ctrl.command(state, 2.0, 0.0, DT)
    assert ctrl.integral > 0.0
    assert ctrl.command(state, 0.0, 0.0, DT) != fresh.command(state, 0.0, 0.0, DT)
    ctrl.reset()
    fresh.reset()
    assert (ctrl.integral, ctrl.reference_speed) == (0.0, None)
    assert ctrl.command(state, 1.0, 0.5, DT) == fresh.command(state, 1.0, 0.5, DT)


def test_pid_hand_derived_first_steps() -> None:
    gains = ControllerParams(kp=2.0, ki=0.2, kd=0.5)
    ctrl = TrackingController(P, gains)
    state = VehicleState(0.0, 0.0, 0.0, 20.0)
    # first command: v_ref = v, e = 0 -> feedforward only
    assert ctrl.command(state, 1.0, 0.0, DT)[0] == pytest.approx(1.0)
    # the car did not move: e = 0.1, ∫e = 0.01, de/dt = 1
    expected = 1.0 + 2.0 * 0.1 + 0.2 * 0.01 + 0.5 * 1.0
    assert ctrl.command(state, 1.0, 0.0, DT)[0] == pytest.approx(expected)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lookahead", 0.0),
        ("kp", -1.0),
        ("ki", float("nan")),
        ("kd", "0"),
        ("integral_limit", -0.1),
        ("max_speed_error", 0.0),
    ],
)
def test_controller_params_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=rf"ControllerParams\.{field}\b"):
        ControllerParams(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("a_x", "a_y", "dt"), [(math.nan, 0.0, DT), (0.0, math.inf, DT), (0, 0, 0)]
)
def test_command_rejects_bad_input(a_x: float, a_y: float, dt: float) -> None:
    with pytest.raises(ValueError):
        TrackingController(P).command(VehicleState(0.0, 0.0, 0.0, 10.0), a_x, a_y, dt)


@pytest.mark.parametrize(
    ("field", "state"),
    [
        ("speed", VehicleState(0.0, 0.0, 0.0, -1.0)),
        ("speed", VehicleState(0.0, 0.0, 0.0, 71.0)),
        ("steer", VehicleState(0.0, 0.0, 0.0, 1.0, steer=0.7)),
        ("x", VehicleState(math.nan, 0.0, 0.0, 1.0)),
        ("accel", VehicleState(0.0, 0.0, 0.0, 1.0, accel=-10.0)),
    ],
)
def test_reset_rejects_states_outside_the_car(field: str, state: VehicleState) -> None:
    ego = EgoVehicle()
    with pytest.raises(ConfigError, match=rf"VehicleState\.{field}\b"):
        ego.reset(state)


def test_reset_adopts_the_car_geometry_and_clears_controller() -> None:
    params = VehicleParams(wheelbase=3.0, cg_to_rear=1.0)
    ego = EgoVehicle(KinematicBicycle(params))
    ego.step(2.0, 0.0, DT)
    start = VehicleState(5.0, 6.0, 0.5, 12.0, steer=0.1)
    ego.reset(start)
    assert ego.state is not start
    assert ego.state.cg_ratio == pytest.approx(1.0 / 3.0)
    assert (ego.state.x, ego.state.y, ego.state.yaw, ego.state.speed) == (5.0, 6.0, 0.5, 12.0)
    assert ego.controller.reference_speed is None
    assert ego.params is params


class _PointMass:
    """A different car model: moves straight at the commanded acceleration, ignores steer."""

    def __init__(self) -> None:
        self.params = VehicleParams()
        self.calls: list[tuple[float, float]] = []

    def step(
        self, state: VehicleState, accel_cmd: float, steer_cmd: float, dt: float
    ) -> VehicleState:
        self.calls.append((accel_cmd, steer_cmd))
        v = state.speed + accel_cmd * dt
        return VehicleState(state.x + 0.5 * (state.speed + v) * dt, state.y, state.yaw, v)


def test_model_is_pluggable() -> None:
    model = _PointMass()
    ego = EgoVehicle(model, state=VehicleState(0.0, 0.0, 0.0, 20.0))
    for _ in range(50):
        ego.step(2.0, 0.0, DT)
    assert len(model.calls) == 50
    # no actuator lag in this model: feedforward alone is exact, 30 m/s and 125 m
    assert ego.state.speed == pytest.approx(30.0, rel=1e-9)
    assert ego.state.x == pytest.approx(125.0, rel=1e-9)
