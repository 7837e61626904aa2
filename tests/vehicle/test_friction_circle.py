"""The friction circle of the vehicle model (``friction_mu``): steady cornering at
√(μ g R), sliding wide beyond it, and braking taking grip from the turn."""

from __future__ import annotations

import math

import pytest

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.vehicle.model import G, KinematicBicycle, VehicleParams, VehicleState

DT = 0.1


def steer_for(params: VehicleParams, radius: float) -> float:
    """The road-wheel angle whose kinematic path has ``radius`` [rad]:
    sin(beta) = cg_to_rear / R and tan(beta) = cg_ratio · tan(steer)."""
    beta = math.asin(params.cg_to_rear / radius)
    return math.atan(math.tan(beta) / params.cg_ratio)


def driven_radius(params: VehicleParams, radius: float, speed: float, accel: float = 0.0,
                  seconds: float = 20.0) -> float:  # fmt: skip
    """The radius of the path driven with the steer for ``radius`` held from ``speed``
    (accelerating at ``accel``), over the second half of ``seconds``: distance over
    heading change [m]."""
    model = KinematicBicycle(params)
    steer = steer_for(params, radius)
    st = VehicleState(0.0, 0.0, 0.0, speed, steer=steer, cg_ratio=params.cg_ratio)
    track = [st]
    for _ in range(round(seconds / DT)):
        st = model.step(st, accel, steer, DT)
        track.append(st)
    half = track[len(track) // 2 :]
    pairs = list(zip(half, half[1:], strict=False))
    dist = sum(math.hypot(q.x - p.x, q.y - p.y) for p, q in pairs)
    turned = sum(math.remainder(q.yaw - p.yaw, 2 * math.pi) for p, q in pairs)
    return dist / abs(turned)


@pytest.mark.parametrize(("mu", "radius"), [(1.0, 50.0), (0.6, 120.0), (1.2, 15.0)])
def test_the_fastest_steady_corner_is_at_sqrt_mu_g_r(mu: float, radius: float) -> None:
    params = VehicleParams(friction_mu=mu, max_speed=100.0)
    expected = math.sqrt(mu * G * radius)
    speeds = [expected * (0.9 + 0.0025 * k) for k in range(81)]  # 0.9 ... 1.1 × expected
    held = [v for v in speeds if driven_radius(params, radius, v) <= 1.005 * radius]
    assert held, "not even 0.9 × sqrt(mu g R) holds the circle"
    assert max(held) == pytest.approx(expected, rel=0.02)


def test_too_fast_it_slides_wide_onto_the_circle_its_grip_holds() -> None:
    params = VehicleParams(friction_mu=1.0, max_speed=100.0)
    v = 1.3 * math.sqrt(G * 50.0)
    assert driven_radius(params, 50.0, v) == pytest.approx(v * v / G, rel=0.01)
    # without a tyre limit the same steer holds 50 m at any speed (the highway's model)
    assert driven_radius(VehicleParams(max_speed=100.0), 50.0, v) == pytest.approx(50.0, rel=0.01)


def test_braking_in_a_corner_takes_grip_from_the_turn() -> None:
    params = VehicleParams(friction_mu=1.0, max_speed=100.0)
    v = 0.98 * math.sqrt(G * 50.0)  # holds the circle coasting ...
    assert driven_radius(params, 50.0, v, seconds=3.0) == pytest.approx(50.0, rel=0.005)
    # ... but braking at 8 m/s² leaves √(9.81² - 8²) = 5.7 m/s² for the turn, less than
    # the ~7 m/s² the circle takes at the speed of 0.3-0.6 s in: it runs wide
    assert driven_radius(params, 50.0, v, accel=-8.0, seconds=0.6) > 1.1 * 50.0


def test_the_grip_caps_traction_and_braking() -> None:
    params = VehicleParams(friction_mu=0.5, max_accel=9.0, max_decel=9.0, max_jerk=1000.0)
    model = KinematicBicycle(params)
    st = VehicleState(0.0, 0.0, 0.0, 20.0, cg_ratio=params.cg_ratio)
    for _ in range(5):
        st = model.step(st, 9.0, 0.0, DT)
    assert st.accel == pytest.approx(0.5 * G)
    after = model.step(st, -9.0, 0.0, DT)
    assert after.accel == pytest.approx(-0.5 * G)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, 5.0])
def test_a_bad_friction_coefficient_is_named(bad: float) -> None:
    with pytest.raises(ConfigError, match="friction_mu"):
        VehicleParams(friction_mu=bad)
