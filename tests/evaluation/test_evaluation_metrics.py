"""Episode metrics on hand-built per-step tables (no SUMO): each value derived by hand."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
import pytest

from sumo_rl_drive.evaluation.metrics import (
    METRIC_COLUMNS,
    count_overtakes,
    episode_metrics,
    lane_change_starts,
)

DT = 0.1  # [s]
RING = 1770.0  # [m]
CAR_COLUMNS = ["t", "vehicle", "ring_s", "lane", "speed", "desired"]


def _times(n: int) -> list[float]:
    return [round(DT * (k + 1), 6) for k in range(n)]  # like info["sim_time_s"]


def make_ego(n: int, **columns: Sequence[object] | object) -> pd.DataFrame:
    """An ego table of ``n`` steps: traveling-lane centre, 100 km/h, unless overridden."""
    base: dict[str, object] = {
        "t": _times(n),
        "reward": 1.0,
        "speed_kmh": 100.0,
        "lane": 0,
        "lane_offset": -0.5,
        "leader_gap_m": math.inf,
        "accel": 0.0,
        "collision": False,
        "offroad": False,
        "ring_s": [100.0 + 2.5 * k for k in range(n)],  # 90 km/h
    }
    base.update(columns)
    return pd.DataFrame({k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else [v] * n)
                         for k, v in base.items()})  # fmt: skip


def no_cars() -> pd.DataFrame:
    return pd.DataFrame(columns=CAR_COLUMNS)


def car_track(
    vehicle: str,
    ego: pd.DataFrame,
    deltas: Sequence[float] | np.ndarray,
    lane: int,
    speed: float | Sequence[float] = 25.0,
    desired: float = 25.0,
) -> pd.DataFrame:
    """A car at ``ego.ring_s + delta`` (wrapped onto the ring) at the ego's first steps,
    driving ``speed`` [m/s] with cruising speed ``desired``."""
    n = len(deltas)
    return pd.DataFrame({
        "t": ego["t"].iloc[:n].to_numpy(),
        "vehicle": vehicle,
        "ring_s": (ego["ring_s"].iloc[:n].to_numpy() + np.asarray(deltas)) % RING,
        "lane": lane,
        "speed": speed,
        "desired": desired,
    })  # fmt: skip


def passing_ego(n: int = 41, s0: float = 100.0) -> pd.DataFrame:
    """An ego in the passing lane moving 3 m per step from ``s0`` (wrapped)."""
    return make_ego(n, lane=1, lane_offset=0.5, ring_s=[(s0 + 3.0 * k) % RING for k in range(n)])


# ---------------------------------------------------------------- overtakes
def test_traveling_lane_car_passed_counts_once() -> None:
    ego = passing_ego()
    deltas = np.linspace(20.0, -20.0, 41)  # 20 m ahead -> 20 m behind, 1 m per step
    cars = car_track("slow", ego, deltas, lane=0)
    assert count_overtakes(ego, cars, RING) == 1
    assert episode_metrics(ego, cars, DT, RING)["overtakes"] == 1


def test_passing_lane_car_passed_does_not_count() -> None:
    ego = passing_ego()
    cars = car_track("fast", ego, np.linspace(20.0, -20.0, 41), lane=1)
    assert count_overtakes(ego, cars, RING) == 0


def test_pass_across_the_ring_wrap_counts_once() -> None:
    ego = passing_ego(s0=1740.0)  # ego from 1740 m over the wrap to 110 m
    assert ego["ring_s"].iloc[0] > 1700 and ego["ring_s"].iloc[-1] < 200
    cars = car_track("slow", ego, np.linspace(20.0, -20.0, 41), lane=0)
    raw = cars["ring_s"].to_numpy()
    assert raw.max() > 1750 and raw.min() < 20  # the car's ring_s wraps too
    assert count_overtakes(ego, cars, RING) == 1


def test_ego_ahead_of_the_wrap_car_behind_it_is_no_pass() -> None:
    # ego just past s = 0, car just before 1770: behind by a few metres, never ahead
    ego = passing_ego(n=11, s0=2.0)
    cars = car_track("slow", ego, np.linspace(-5.0, -25.0, 11), lane=0)
    assert cars["ring_s"].iloc[0] > 1760
    assert count_overtakes(ego, cars, RING) == 0


def test_car_only_behind_does_not_count() -> None:
    ego = passing_ego()
    cars = car_track("behind", ego, np.linspace(-5.0, -45.0, 41), lane=0)
    assert count_overtakes(ego, cars, RING) == 0


def test_car_ahead_that_is_not_reached_does_not_count() -> None:
    ego = passing_ego()
    cars = car_track("ahead", ego, np.linspace(40.0, 1.0, 40), lane=0)
    assert count_overtakes(ego, cars, RING) == 0


def test_several_cars_each_counted() -> None:
    ego = passing_ego()
    cars = pd.concat([
        car_track("a", ego, np.linspace(20.0, -20.0, 41), lane=0),
        car_track("b", ego, np.linspace(30.0, -10.0, 41), lane=0),
        car_track("c", ego, np.linspace(20.0, -20.0, 41), lane=1),  # passing lane: no
    ])  # fmt: skip
    assert count_overtakes(ego, cars, RING) == 2


def test_far_away_jump_is_not_a_pass() -> None:
    # a car seen 60 m ahead, then (after a gap in the 200 m list) 60 m behind
    ego = passing_ego(n=2)
    cars = car_track("far", ego, [60.0, -60.0], lane=0)
    assert count_overtakes(ego, cars, RING) == 0


def test_no_cars_no_overtakes() -> None:
    assert count_overtakes(passing_ego(), no_cars(), RING) == 0


# ---------------------------------------------------------------- lane changes
# p from the traveling-lane centre (-0.5) to the passing-lane centre (+0.5)
RAMP_UP = [-0.5, -0.5, -0.5, -0.3, -0.1, 0.1, 0.3, 0.5, 0.5]
GAPS_UP = [40.0, 35.0, 30.0, 29.0, 28.0, 50.0, 50.0, 50.0, 50.0]


def _lanes(p: Sequence[float]) -> list[int]:
    return [0 if x < 0 else 1 for x in p]  # as the env: lane 0 if p < 0


def test_one_change_gap_where_it_started() -> None:
    ego = make_ego(len(RAMP_UP), lane_offset=RAMP_UP, lane=_lanes(RAMP_UP), leader_gap_m=GAPS_UP)
    # the last step at the traveling-lane centre before the crossing at row 5 is row 2
    assert lane_change_starts(ego) == [2]
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["lane_changes"] == 1
    assert m["lane_change_gap_m"] == pytest.approx(30.0)


def test_there_and_back_counts_two_changes_one_gap() -> None:
    p = RAMP_UP + [0.3, 0.1, -0.1, -0.3, -0.5, -0.5]
    gaps = GAPS_UP + [50.0, 50.0, 10.0, 12.0, 14.0, 16.0]  # back in the traveling lane
    ego = make_ego(len(p), lane_offset=p, lane=_lanes(p), leader_gap_m=gaps)
    assert lane_change_starts(ego) == [2]  # the 1 -> 0 change is not a start
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["lane_changes"] == 2
    assert m["lane_change_gap_m"] == pytest.approx(30.0)


def test_gap_is_the_mean_over_changes_and_ignores_no_leader() -> None:
    p = RAMP_UP + [0.3, 0.1, -0.1, -0.3, -0.5] + RAMP_UP + [0.3, 0.1, -0.1, -0.3, -0.5] + RAMP_UP
    gaps = (GAPS_UP + [50.0] * 5 + [20.0 if k == 2 else 60.0 for k in range(9)] + [50.0] * 5
            + [math.inf] * 9)  # fmt: skip
    ego = make_ego(len(p), lane_offset=p, lane=_lanes(p), leader_gap_m=gaps)
    assert lane_change_starts(ego) == [2, 16, 30]
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["lane_changes"] == 5
    assert m["lane_change_gap_m"] == pytest.approx((30.0 + 20.0) / 2)


def test_no_change_gap_is_nan() -> None:
    m = episode_metrics(make_ego(20, leader_gap_m=25.0), no_cars(), DT, RING)
    assert m["lane_changes"] == 0
    assert math.isnan(m["lane_change_gap_m"])


def test_change_without_a_centred_step_starts_in_the_traveling_lane() -> None:
    # 0 -> 1 -> 0 -> 1 weaving across the line, never back at the traveling-lane centre:
    # the second start is the first traveling-lane step of the stay, not a passing-lane row
    p = [-0.5, -0.3, -0.1, 0.1, -0.1, -0.2, 0.1, 0.3]
    gaps = [30.0, 30.0, 30.0, 80.0, 15.0, 15.0, 80.0, 80.0]
    ego = make_ego(len(p), lane_offset=p, lane=_lanes(p), leader_gap_m=gaps)
    starts = lane_change_starts(ego)
    assert starts == [0, 4]
    assert all(ego["lane"].iloc[i] == 0 for i in starts)
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["lane_changes"] == 3
    assert m["lane_change_gap_m"] == pytest.approx((30.0 + 15.0) / 2)


# ---------------------------------------------------------------- the rest
def test_collision_on_the_last_step() -> None:
    n = 50
    ego = make_ego(n, collision=[False] * (n - 1) + [True])
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["sim_time_s"] == pytest.approx(5.0)
    assert m["collisions"] == 1
    assert m["collisions_per_1000s"] == pytest.approx(1000.0 / 5.0)


def test_a_collision_lasting_several_steps_is_one_event() -> None:
    hit = [False] * 10 + [True] * 3 + [False] * 5 + [True] * 2
    m = episode_metrics(make_ego(len(hit), collision=hit), no_cars(), DT, RING)
    assert m["collisions"] == 2
    assert m["collisions_per_1000s"] == pytest.approx(1000.0 * 2 / 2.0)


def test_collision_from_the_first_step() -> None:
    m = episode_metrics(make_ego(4, collision=[True, True, False, False]), no_cars(), DT, RING)
    assert m["collisions"] == 1


def test_no_collision() -> None:
    m = episode_metrics(make_ego(30), no_cars(), DT, RING)
    assert m["collisions"] == 0
    assert m["collisions_per_1000s"] == 0.0
    assert m["offroad"] == 0


def test_offroad_is_a_flag() -> None:
    ego = make_ego(10, offroad=[False] * 8 + [True, True])
    assert episode_metrics(ego, no_cars(), DT, RING)["offroad"] == 1


def test_traveling_lane_share_and_mean_speed() -> None:
    lanes = [0] * 30 + [1] * 10
    speeds = [90.0] * 20 + [120.0] * 20
    ego = make_ego(40, lane=lanes, lane_offset=[-0.5 if x == 0 else 0.5 for x in lanes],
                   speed_kmh=speeds)  # fmt: skip
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["traveling_lane_share"] == pytest.approx(0.75)
    assert m["mean_speed_kmh"] == pytest.approx(105.0)
    assert m["sim_time_s"] == pytest.approx(4.0)


def test_return_is_the_sum_of_rewards() -> None:
    rewards = [0.5, 0.25, 1.0, 0.0, -0.75]
    m = episode_metrics(make_ego(5, reward=rewards), no_cars(), DT, RING)
    assert m["return"] == pytest.approx(1.0)


def test_mean_abs_jerk_of_an_accel_ramp() -> None:
    # accel 0 -> 1.5 m/s² in 0.5 m/s² steps (jerk 5 m/s³), hold, back to 0 in one step
    accel = [0.0, 0.5, 1.0, 1.5, 1.5, 0.0]
    # |Δa| / dt = 5, 5, 5, 0, 15 -> mean 30 / 5 = 6 m/s³
    m = episode_metrics(make_ego(6, accel=accel), no_cars(), DT, RING)
    assert m["mean_abs_jerk"] == pytest.approx(6.0)


def test_single_step_has_no_jerk() -> None:
    m = episode_metrics(make_ego(1, accel=2.0), no_cars(), DT, RING)
    assert m["mean_abs_jerk"] == 0.0


def test_metrics_have_exactly_the_columns() -> None:
    m = episode_metrics(make_ego(3), no_cars(), DT, RING)
    assert list(m) == METRIC_COLUMNS


# ---------------------------------------------------------------- safety margins
# make_ego drives 100 km/h (27.78 m/s); car lengths 5 m, so a centre distance d is a
# bumper gap of d - 5 m.
V_EGO = 100.0 / 3.6


def test_headway_and_ttc_to_the_closest_leader() -> None:
    ego = make_ego(3)
    near = car_track("near", ego, [35.0, 30.0, 25.0], lane=0, speed=V_EGO - 5.0)
    far = car_track("far", ego, [80.0, 80.0, 80.0], lane=0, speed=V_EGO - 10.0)
    m = episode_metrics(ego, pd.concat([near, far]), DT, RING)
    assert m["min_headway_s"] == pytest.approx(20.0 / V_EGO)  # gap 20 m at the last step
    assert m["min_ttc_s"] == pytest.approx(20.0 / 5.0)


def test_ttc_is_nan_when_never_closing_and_cars_in_other_lanes_do_not_count() -> None:
    ego = make_ego(3)
    faster = car_track("faster", ego, [20.0, 21.0, 22.0], lane=0, speed=V_EGO + 3.0)
    beside = car_track("beside", ego, [8.0, 8.0, 8.0], lane=1, speed=V_EGO - 20.0)
    m = episode_metrics(ego, pd.concat([faster, beside]), DT, RING)
    assert m["min_headway_s"] == pytest.approx(15.0 / V_EGO)
    assert math.isnan(m["min_ttc_s"])


def test_closing_slower_than_a_tenth_of_a_metre_per_second_is_not_closing() -> None:
    ego = make_ego(2)
    crawl = car_track("crawl", ego, [30.0, 30.0], lane=0, speed=V_EGO - 1e-9)
    assert math.isnan(episode_metrics(ego, crawl, DT, RING)["min_ttc_s"])


def test_no_leader_gives_nan_margins() -> None:
    ego = make_ego(3)
    behind = car_track("behind", ego, [-30.0, -30.0, -30.0], lane=0)
    m = episode_metrics(ego, behind, DT, RING)
    assert math.isnan(m["min_headway_s"]) and math.isnan(m["min_ttc_s"])


def test_leader_found_across_the_ring_seam() -> None:
    ego = make_ego(1, ring_s=RING - 10.0)
    ahead = car_track("ahead", ego, [25.0], lane=0, speed=V_EGO - 2.0)  # at s = 15 m
    m = episode_metrics(ego, ahead, DT, RING)
    assert m["min_headway_s"] == pytest.approx(20.0 / V_EGO)
    assert m["min_ttc_s"] == pytest.approx(10.0)


def test_held_up_counts_slowed_cars_behind_in_the_ego_lane() -> None:
    ego = make_ego(4)
    slowed = car_track("slowed", ego, [-20.0] * 4, lane=0, speed=[36.0, 30.0, 28.0, 27.9],
                       desired=36.1)  # fmt: skip
    free = car_track("free", ego, [-60.0] * 4, lane=0, speed=36.0, desired=36.1)  # within 1 km/h
    other_lane = car_track("other", ego, [-20.0] * 4, lane=1, speed=20.0, desired=36.1)
    ahead = car_track("ahead", ego, [40.0] * 4, lane=0, speed=20.0, desired=36.1)
    m = episode_metrics(ego, pd.concat([slowed, free, other_lane, ahead]), DT, RING)
    assert m["held_up_veh_s"] == pytest.approx(3 * DT)  # "slowed" at its last 3 steps


def test_no_cars_hold_nobody_up() -> None:
    m = episode_metrics(make_ego(5), no_cars(), DT, RING)
    assert m["held_up_veh_s"] == 0.0
    assert math.isnan(m["min_headway_s"]) and math.isnan(m["min_ttc_s"])


# ---------------------------------------------------------------- laps (circuits)
def test_laps_are_timed_between_start_line_crossings() -> None:
    # 20 m/s on a 1770 m ring from the start line: a lap every 88.5 s, 200 s driven
    n = 2000
    ego = make_ego(n, ring_s=[(2.0 * (k + 1)) % RING for k in range(n)])
    m = episode_metrics(ego, no_cars(), DT, RING, circuit=True)
    assert m["laps"] == 2
    assert m["best_lap_s"] == pytest.approx(88.5, abs=1e-6)
    assert m["mean_lap_s"] == pytest.approx(88.5, abs=1e-6)


def test_a_start_past_the_line_times_laps_from_the_first_crossing() -> None:
    n = 2000  # from 900 m: crossings at 43.5 s and 132 s, one complete lap
    ego = make_ego(n, ring_s=[(900.0 + 2.0 * (k + 1)) % RING for k in range(n)])
    m = episode_metrics(ego, no_cars(), DT, RING, circuit=True)
    assert m["laps"] == 1 and m["best_lap_s"] == pytest.approx(88.5, abs=1e-6)


def test_the_highway_has_no_lap_times() -> None:
    n = 2000
    ego = make_ego(n, ring_s=[(2.0 * (k + 1)) % RING for k in range(n)])
    m = episode_metrics(ego, no_cars(), DT, RING)
    assert m["laps"] == 0 and math.isnan(m["best_lap_s"]) and math.isnan(m["mean_lap_s"])
