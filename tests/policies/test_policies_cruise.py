"""The cruise rule driver on hand-built situations (the shipped ring's geometry, no SUMO),
and driving real SUMO traffic on a tight ring."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import stand_in_env

from sumo_rl_drive.evaluation.evaluate import evaluate
from sumo_rl_drive.policies.cruise import CruiseDriver
from sumo_rl_drive.units import MS_PER_KMH

ROOT = Path(__file__).resolve().parents[2]
KMH = MS_PER_KMH


situation = stand_in_env


STRAIGHT_S = 100.0  # on the south straight; the next curve (R 200 m) starts ~160 m ahead


@pytest.fixture
def g(left_geometry: Any) -> Any:
    return left_geometry


def toward(g: Any, lane: int, a_y: float) -> float:
    """``a_y`` [m/s², + left] as a push toward ``lane``'s side of the road."""
    return a_y * math.copysign(1.0, g.lane_centre_d(lane) - g.lane_centre_d(1 - lane))


def test_a_slow_leader_with_a_free_passing_lane_is_overtaken(g: Any) -> None:
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 90 * KMH, (40.0, 0, 80 * KMH))
    driver = CruiseDriver()
    _, a_y = driver.accelerations(env)
    assert driver.target == 1 and driver.lane_changes == 1
    assert toward(g, 1, a_y) > 0.5  # it steers over


def test_a_slow_leader_it_already_follows_is_overtaken(g: Any) -> None:
    # behind it at its 70 km/h (the first version compared the leader with its own speed)
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 70 * KMH, (30.0, 0, 70 * KMH))
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == 1


def test_a_leader_a_little_slower_than_wished_is_followed(g: Any) -> None:
    # 103 km/h: the passing lane's lower lane term would cost more than the 7 km/h gain
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 103 * KMH, (40.0, 0, 103 * KMH))
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == 0 and driver.lane_changes == 0


@pytest.mark.parametrize(
    "car",
    [
        (-25.0, 1, 130 * KMH),  # closing fast from behind
        (2.0, 1, 90 * KMH),  # alongside
        (14.0, 1, 70 * KMH),  # just ahead and slower
    ],
)
def test_no_move_into_a_gap_that_is_not_there(g: Any, car: tuple[float, int, float]) -> None:
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 90 * KMH, (40.0, 0, 80 * KMH), car)
    driver = CruiseDriver()
    _, a_y = driver.accelerations(env)
    assert driver.target == 0 and driver.lane_changes == 0
    assert abs(a_y) < 0.1  # holds its lane centre


def test_a_car_far_behind_leaves_the_gap_open(g: Any) -> None:
    env = situation(
        g, STRAIGHT_S, g.lane_centre_d(0), 90 * KMH, (40.0, 0, 80 * KMH), (-150.0, 1, 130 * KMH)
    )
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == 1


def test_back_to_the_traveling_lane_once_it_is_free(g: Any) -> None:
    # the car it passed is behind and slower, nothing ahead in the traveling lane
    env = situation(g, STRAIGHT_S, g.lane_centre_d(1), 110 * KMH, (-40.0, 0, 90 * KMH))
    driver = CruiseDriver()
    _, a_y = driver.accelerations(env)
    assert driver.target == 0
    assert toward(g, 0, a_y) > 0.5


def test_no_return_while_the_traveling_lane_ahead_is_slow(g: Any) -> None:
    # just past one slow car, the next one ahead: returning would only mean passing again
    # (the first version went back and forth hundreds of times an episode)
    env = situation(
        g,
        STRAIGHT_S,
        g.lane_centre_d(1),
        100 * KMH,
        (-12.0, 0, 90 * KMH),
        (60.0, 0, 90 * KMH),
    )
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == 1 and driver.lane_changes == 0


@pytest.mark.parametrize("lane", [0, 1])
def test_between_the_pass_and_the_return_threshold_it_keeps_its_lane(g: Any, lane: int) -> None:
    # a 101 km/h traveling-lane leader: not slow enough to pass (under 99 km/h), not fast
    # enough to return behind (103 km/h and faster): it stays in whichever lane it is in
    env = situation(g, STRAIGHT_S, g.lane_centre_d(lane), 101 * KMH, (40.0, 0, 101 * KMH))
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == lane and driver.lane_changes == 0
    faster = situation(g, STRAIGHT_S, g.lane_centre_d(1), 104 * KMH, (40.0, 0, 104 * KMH))
    driver = CruiseDriver()
    driver.accelerations(faster)
    assert driver.target == 0


def test_on_a_free_road_it_pulls_hard_toward_its_desired_speed(g: Any) -> None:
    # IDM's δ = 16: 3 km/h under 110 it still asks 0.54 m/s² (δ = 4: 0.16), so a copy
    # whose action is off by a little settles near the desired speed, not km/h under it
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 107 * KMH)
    assert CruiseDriver().accelerations(env)[0] > 0.5
    assert CruiseDriver(accel_exponent=4.0).accelerations(env)[0] < 0.2


@pytest.mark.parametrize("lane", [0, 1])
def test_a_move_out_needs_less_room_than_a_move_back(g: Any, lane: int) -> None:
    # a car 27 m behind (bumper to bumper) in the target lane at the ego's 90 km/h: room
    # enough to pull out (8 m + 0.6 s = 23 m), not to merge back (10 m + 0.8 s = 30 m)
    slow_leader = (40.0, 0, 80 * KMH)  # a reason to leave the traveling lane
    other = 1 - lane
    cars = [(-32.0, other, 90 * KMH)] + ([slow_leader] if lane == 0 else [])
    env = situation(g, STRAIGHT_S, g.lane_centre_d(lane), 90 * KMH, *cars)
    driver = CruiseDriver()
    driver.accelerations(env)
    assert driver.target == 1  # out: it moves over; back: it stays out
    assert driver.lane_changes == (1 if lane == 0 else 0)


def test_a_move_is_called_off_when_a_car_comes_alongside(g: Any) -> None:
    d_mid = 0.7 * g.lane_centre_d(0)  # on its way, its centre still in the traveling lane
    free = situation(g, STRAIGHT_S, d_mid, 90 * KMH, (40.0, 0, 80 * KMH))
    driver = CruiseDriver()
    driver.accelerations(free)
    assert driver.target == 1
    crowded = situation(g, STRAIGHT_S, d_mid, 90 * KMH, (40.0, 0, 80 * KMH), (1.0, 1, 95 * KMH))
    driver.accelerations(crowded)
    assert driver.target == 0


def test_it_brakes_ahead_of_a_curve_it_is_too_fast_for(g: Any) -> None:
    # R 200 m: at most 20 m/s = 72 km/h; from 100 km/h, 124 m of braking at 1.5 m/s²
    driver = CruiseDriver(curve_accel=2.0)
    near = situation(g, STRAIGHT_S + 100.0, g.lane_centre_d(0), 100 * KMH)  # ~60 m ahead
    assert driver.accelerations(near)[0] < -1.0
    far = situation(g, STRAIGHT_S, g.lane_centre_d(0), 100 * KMH)  # ~160 m ahead
    assert driver.accelerations(far)[0] > 0
    assert CruiseDriver().accelerations(situation(g, STRAIGHT_S, 1.75, 100 * KMH))[0] > 0


@pytest.mark.sumo
def test_it_drives_a_tight_ring_and_overtakes_without_incident(tmp_path: Path) -> None:
    # v02: R 120 m curves (keep-lane leaves them at its 110 km/h), 60 km/h traveling lane
    table = evaluate(
        "cruise",
        ROOT / "routes" / "validation" / "v02-sparse-slow.yaml",
        episodes=2,
        seed=1000,
        out_dir=tmp_path / "cruise",
        length_s=60.0,
    )
    assert (table["collisions"] == 0).all() and (table["offroad"] == 0).all()
    assert (table["sim_time_s"] >= 59.9).all()
    assert table["overtakes"].sum() >= 1
    assert table["mean_speed_kmh"].min() > 80.0  # not stuck behind the 60 km/h cars


def test_behind_a_slow_leader_it_keeps_the_gap_the_risk_term_wants(g: Any) -> None:
    # 60 km/h behind a 60 km/h car 29 m ahead (bumper to bumper): IDM's 2 m + 1.5 s = 27 m
    # would close in to 32 m centre to centre; the 30 m floor holds back at 35 m, where the
    # car adds 0.047 to highway-paper's risk sum instead of 0.077
    env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 60 * KMH, (34.0, 0, 60 * KMH))
    assert CruiseDriver().accelerations(env)[0] < 0.0
    assert CruiseDriver(follow_gap_m=0.0).accelerations(env)[0] > 0.0


IGNORED_TRAFFIC = [  # the passing lane's cars and the traveling lane's behind
    [],
    [(5.0, 1, 150 * KMH)],  # alongside
    [(60.0, 1, 150 * KMH), (-40.0, 1, 150 * KMH), (-20.0, 0, 140 * KMH)],
    [(-15.0, 1, 130 * KMH), (25.0, 1, 120 * KMH), (120.0, 1, 140 * KMH), (-8.0, 0, 60 * KMH)],
]


@pytest.mark.parametrize("leader", [None, (50.0, 0, 105 * KMH), (25.0, 0, 110 * KMH)])
def test_where_it_says_it_sees_only_its_leader_its_action_ignores_the_rest(
    g: Any, leader: tuple[float, int, float] | None
) -> None:
    own = [] if leader is None else [leader, (leader[0] + 30.0, 0, 70 * KMH)]  # one beyond
    actions = []
    for cars in IGNORED_TRAFFIC:
        env = situation(g, STRAIGHT_S, g.lane_centre_d(0), 112 * KMH, *own, *cars)
        driver = CruiseDriver()
        actions.append(driver.act(env))
        assert driver.sees_only_its_leader(env) and driver.target == 0
    for action in actions[1:]:
        np.testing.assert_array_equal(action, actions[0])


def test_it_looks_across_behind_a_slow_leader_in_the_passing_lane_or_mid_move(g: Any) -> None:
    slow = (40.0, 0, 80 * KMH)
    blocked = situation(g, STRAIGHT_S, g.lane_centre_d(0), 90 * KMH, slow, (2.0, 1, 95 * KMH))
    driver = CruiseDriver()
    driver.act(blocked)  # stays behind the slow car only because the passing lane is full
    assert driver.target == 0 and not driver.sees_only_its_leader(blocked)
    passing = situation(g, STRAIGHT_S, g.lane_centre_d(1), 120 * KMH)
    driver = CruiseDriver()
    driver.act(passing)
    assert not driver.sees_only_its_leader(passing)
    d_mid = 0.7 * g.lane_centre_d(0)  # called off mid-move: the target lane's gap decided it
    driver = CruiseDriver()
    driver.act(situation(g, STRAIGHT_S, d_mid, 90 * KMH, slow))
    crowded = situation(g, STRAIGHT_S, d_mid, 90 * KMH, slow, (1.0, 1, 95 * KMH))
    driver.act(crowded)
    assert driver.target == 0 and not driver.sees_only_its_leader(crowded)
