"""The cut-in guard on hand-built situations (the shipped ring's geometry, no SUMO)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
import pytest
from helpers import stand_in_env

from sumo_rl_drive.policies.guard import CutInGuard, GuardedTraining

SPEED = 30.0  # ego speed [m/s]
POLICY_ACTION = np.array([0.5, -0.8], dtype=np.float32)  # accelerate, steer to the right


def situation(geometry: Any, ego_d: float, drift: float, *others: tuple[float, int, float]) -> Any:
    """A stand-in env on the south straight: the ego ``ego_d`` off the centreline, heading
    ``drift`` rad off the road; others as (ring distance from the ego [m], lane, speed)."""
    s0 = geometry.project(100.0, -198.25).s
    return stand_in_env(geometry, s0, ego_d, SPEED, *others, drift=drift)


@pytest.fixture
def g(left_geometry: Any) -> Any:
    return left_geometry


def toward_passing(g: Any) -> float:
    """A heading offset that moves the ego toward the passing lane (right, left-hand)."""
    return math.copysign(0.05, g.lane_centre_d(1) - g.lane_centre_d(0))


def test_a_change_in_front_of_a_closing_car_is_vetoed(g: Any) -> None:
    env = situation(g, g.lane_centre_d(0), toward_passing(g), (-13.0, 1, SPEED + 10.0))
    guard = CutInGuard()
    assert guard.blocked_lane(env) == 0
    action = guard.filter(POLICY_ACTION, env)
    assert g.lane_centre_d(1) < 0  # left-hand: the passing lane is to the right ...
    assert action[1] > 0  # ... so keeping the lane steers left, against the policy's -0.8
    assert action[0] <= POLICY_ACTION[0]
    assert guard.overrides == 1


def test_a_car_far_enough_behind_does_not_block(g: Any) -> None:
    env = situation(g, g.lane_centre_d(0), toward_passing(g), (-60.0, 1, SPEED + 10.0))
    guard = CutInGuard()
    assert guard.blocked_lane(env) is None
    np.testing.assert_array_equal(guard.filter(POLICY_ACTION, env), POLICY_ACTION)
    assert guard.overrides == 0


def test_no_lane_change_no_veto_even_with_a_car_alongside(g: Any) -> None:
    env = situation(g, g.lane_centre_d(0), 0.0, (0.0, 1, SPEED + 10.0))
    assert CutInGuard().blocked_lane(env) is None


def test_a_car_alongside_or_a_slower_car_just_ahead_blocks(g: Any) -> None:
    alongside = situation(g, g.lane_centre_d(0), toward_passing(g), (3.0, 1, SPEED))
    assert CutInGuard().blocked_lane(alongside) == 0
    ahead = situation(g, g.lane_centre_d(0), toward_passing(g), (20.0, 1, SPEED - 8.0))
    assert CutInGuard().blocked_lane(ahead) == 0  # gap 15 m, reached in 1.9 s


def test_anticipating_it_blocks_an_action_that_would_start_the_change(g: Any) -> None:
    still = situation(g, g.lane_centre_d(0), 0.0, (-13.0, 1, SPEED + 10.0))  # not moving yet
    assert CutInGuard().blocked_lane(still, POLICY_ACTION) is None
    assert CutInGuard(anticipate_mps2=0.5).blocked_lane(still, POLICY_ACTION) == 0
    away = np.array([0.5, 0.3], dtype=np.float32)  # steering away from the passing lane
    assert CutInGuard(anticipate_mps2=0.5).blocked_lane(still, away) is None


def test_once_across_the_guard_lets_the_change_finish(g: Any) -> None:
    past_middle = g.lane_centre_d(1) * 0.3  # the ego's centre already in the passing lane
    env = situation(g, past_middle, toward_passing(g), (-13.0, 1, SPEED + 10.0))
    assert CutInGuard().blocked_lane(env) is None


def test_held_behind_a_slow_leader_it_brakes(g: Any) -> None:
    env = situation(
        g, g.lane_centre_d(0), toward_passing(g), (-13.0, 1, SPEED + 10.0), (12.0, 0, 25.0)
    )
    action = CutInGuard().filter(POLICY_ACTION, env)
    assert action[0] < 0  # IDM brakes for the car 7 m ahead closing at 5 m/s


class StandInEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """A highway stand-in for :class:`GuardedTraining`: one fixed situation, reward 0.5."""

    action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, situation: Any) -> None:
        self.__dict__.update(vars(situation))
        self.received: list[np.ndarray] = []

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.received.append(action)
        return np.zeros(1, np.float32), 0.5, False, False, {}


def test_training_behind_the_guard_charges_its_correction_only_when_it_overrides(g: Any) -> None:
    closing = StandInEnv(situation(g, g.lane_centre_d(0), toward_passing(g), (-13.0, 1, 40.0)))
    wrapped = GuardedTraining(closing, penalty=1.0)  # type: ignore[arg-type]
    _, reward, _, _, info = wrapped.step(POLICY_ACTION)
    assert info["guard_override"] is True
    assert closing.received[0][1] > 0  # the env got lane keeping, not the policy's -0.8
    correction = np.abs(closing.received[0] - POLICY_ACTION).sum()  # > 0.8
    assert reward == pytest.approx(0.5 - correction) and reward < -0.3
    free = StandInEnv(situation(g, g.lane_centre_d(0), toward_passing(g), (-60.0, 1, 40.0)))
    wrapped = GuardedTraining(free, penalty=1.0)  # type: ignore[arg-type]
    _, reward, _, _, info = wrapped.step(POLICY_ACTION)
    assert reward == 0.5 and info["guard_override"] is False
    np.testing.assert_array_equal(free.received[0], POLICY_ACTION)
