"""Evaluation items on hand-built StepData."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from sumo_rl_drive.reward.functions import lower_threshold, target
from sumo_rl_drive.reward.items import ITEMS, StepData, step_data


def step(**kw: Any) -> StepData:
    """110 km/h in the traveling-lane centre, no actions, no cars, unless overridden."""
    base: dict[str, Any] = {
        "speed_kmh": 110.0,
        "lateral_speed": 0.0,
        "lane_offset": -0.5,
        "heading_error": 0.0,
        "accel_x": 0.0,
        "accel_y": 0.0,
        "prev_accel_x": 0.0,
        "prev_accel_y": 0.0,
        "dt": 0.1,
        "others_xy": np.zeros((0, 2)),
        "others_rel_speed": np.zeros(0),
        "leader_gap_m": math.inf,
    }
    base.update(kw)
    return StepData(**base)


def cars(*rows: tuple[float, float, float]) -> dict[str, np.ndarray]:
    """(x, y, rel_speed) rows -> the StepData fields."""
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    return {"others_xy": arr[:, :2], "others_rel_speed": arr[:, 2]}


def item(name: str, data: StepData) -> float:
    return ITEMS[name].compute(data)


def test_edge_margin_item_defaults_to_inf() -> None:
    assert item("edge_margin_m", step()) == math.inf


def test_stepdata_is_frozen_with_the_agreed_fields() -> None:
    names = [f.name for f in dataclasses.fields(StepData)]
    assert names == [
        "speed_kmh",
        "lateral_speed",
        "lane_offset",
        "heading_error",
        "accel_x",
        "accel_y",
        "prev_accel_x",
        "prev_accel_y",
        "dt",
        "others_xy",
        "others_rel_speed",
        "leader_gap_m",
        "edge_margin_m",
    ]
    with pytest.raises(dataclasses.FrozenInstanceError):
        step().speed_kmh = 1.0  # type: ignore[misc]


def test_step_data_builds_the_same_frozen_stepdata() -> None:
    want = step(others_xy=np.array([[10.0, 3.5]]), others_rel_speed=np.array([-2.0]))
    values = [getattr(want, f.name) for f in dataclasses.fields(StepData)]
    got = step_data(*values)
    assert type(got) is StepData and got == want
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.speed_kmh = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        step_data(*values[:-1])  # every field must be given


def test_registry_has_the_items_with_descriptions_and_units() -> None:
    required = {
        "speed_kmh",
        "lateral_speed",
        "lane_offset",
        "heading_error",
        "accel_x",
        "accel_y",
        "jerk_x",
        "jerk_y",
        "risk",
        "leader_gap_m",
        "time_headway_s",
        "min_ttc_s",
        "rear_ttc_s",
        "rear_closing_lateral_m",
    }
    assert required <= set(ITEMS)
    data = step(**cars((30.0, 0.0, -5.0)), leader_gap_m=25.0)
    for name, it in ITEMS.items():
        assert it.name == name and it.description and it.unit
        assert isinstance(it.compute(data), float)


def test_direct_items_pass_through() -> None:
    data = step(
        speed_kmh=95.0,
        lateral_speed=0.3,
        lane_offset=0.4,
        heading_error=-0.1,
        accel_x=1.5,
        accel_y=-2.0,
        leader_gap_m=12.0,
    )
    assert item("speed_kmh", data) == 95.0
    assert item("lateral_speed", data) == 0.3
    assert item("lane_offset", data) == 0.4
    assert item("heading_error", data) == -0.1
    assert item("accel_x", data) == 1.5
    assert item("accel_y", data) == -2.0
    assert item("leader_gap_m", data) == 12.0


def test_jerk() -> None:
    data = step(accel_x=1.0, prev_accel_x=0.5, accel_y=-1.0, prev_accel_y=1.0, dt=0.1)
    assert item("jerk_x", data) == pytest.approx(5.0)  # (1 - 0.5) / 0.1
    assert item("jerk_y", data) == pytest.approx(-20.0)  # (-1 - 1) / 0.1
    with pytest.raises(ValueError, match="dt must be > 0"):
        item("jerk_x", step(dt=0.0))


def test_risk() -> None:
    assert item("risk", step()) == 0.0
    # one car 30 m ahead in the lane: exp(-(900/400 + 0)) = exp(-2.25) ≈ 0.1054
    assert item("risk", step(**cars((30.0, 0.0, 0.0)))) == pytest.approx(math.exp(-2.25))
    assert math.exp(-2.25) == pytest.approx(0.1054, abs=1e-4)
    # alongside: exp(0) = 1; behind is the same as ahead
    assert item("risk", step(**cars((0.0, 0.0, 0.0)))) == pytest.approx(1.0)
    assert item("risk", step(**cars((-30.0, 0.0, 0.0)))) == pytest.approx(math.exp(-2.25))
    # sum: (20, 0) -> exp(-1); (0, 3.5) -> exp(-12.25/3)
    two = step(**cars((20.0, 0.0, 0.0), (0.0, 3.5, 0.0)))
    assert item("risk", two) == pytest.approx(math.exp(-1.0) + math.exp(-12.25 / 3.0))


def test_time_headway() -> None:
    # 36 km/h = 10 m/s, gap 36 m -> 3.6 s
    assert item("time_headway_s", step(speed_kmh=36.0, leader_gap_m=36.0)) == pytest.approx(3.6)
    assert item("time_headway_s", step(leader_gap_m=math.inf)) == math.inf
    assert item("time_headway_s", step(speed_kmh=0.0, leader_gap_m=10.0)) == math.inf
    assert item("time_headway_s", step(speed_kmh=-5.0, leader_gap_m=10.0)) == math.inf


def test_min_ttc() -> None:
    assert item("min_ttc_s", step()) == math.inf
    data = step(
        **cars(
            (40.0, 0.0, -10.0),  # ahead, in lane, closing at 10 m/s -> 4 s
            (20.0, 0.5, -2.0),  # ahead, in lane, closing at 2 m/s -> 10 s
            (10.0, 3.5, -20.0),  # other lane: ignored
            (-10.0, 0.0, -5.0),  # behind: ignored
            (15.0, 0.0, 1.0),  # opening: ignored
        )
    )
    assert item("min_ttc_s", data) == pytest.approx(4.0)
    assert item("min_ttc_s", step(**cars((15.0, 0.0, 1.0)))) == math.inf


def test_rear_ttc() -> None:
    assert item("rear_ttc_s", step()) == math.inf
    data = step(
        **cars(
            (-13.0, 2.5, 10.0),  # behind, in the band, closing at 10 m/s -> 1.3 s
            (-30.0, 0.0, 5.0),  # behind, in lane, closing at 5 m/s -> 6 s
            (-5.0, 3.5, 20.0),  # behind but a lane away: ignored
            (10.0, 0.0, 5.0),  # ahead: ignored
            (-8.0, 0.0, -1.0),  # behind and falling back: ignored
        )
    )
    assert item("rear_ttc_s", data) == pytest.approx(1.3)
    assert item("rear_ttc_s", step(**cars((-5.0, 3.5, 20.0)))) == math.inf


def test_rear_closing_lateral() -> None:
    assert item("rear_closing_lateral_m", step()) == math.inf
    data = step(
        **cars(
            (-13.0, 2.5, 10.0),  # TTC 1.3 s: counts, 2.5 m to the side
            (-20.0, -3.2, 10.0),  # TTC 2 s on the other side: counts, 3.2 m
            (-40.0, 0.0, 10.0),  # TTC 4 s: ignored
            (-8.0, 0.0, -1.0),  # falling back: ignored
            (5.0, 0.5, 5.0),  # ahead: ignored
        )
    )
    assert item("rear_closing_lateral_m", data) == pytest.approx(2.5)
    assert item("rear_closing_lateral_m", step(**cars((-40.0, 0.0, 10.0)))) == math.inf


def test_inf_items_evaluate_sanely() -> None:
    headway = item("time_headway_s", step())
    assert lower_threshold(headway, tau=2.0, alpha=1.0) == 1.0
    assert target(headway, o=2.0, alpha=1.0) == 0.0
    assert lower_threshold(item("min_ttc_s", step()), tau=3.0, alpha=1.0) == 1.0


def test_items_take_the_cars_as_arrays_or_as_plain_pairs_alike() -> None:
    # the env passes (x, y) pairs and a tuple of speeds; users and tests pass arrays
    rows = [(12.0, 0.4, -3.0), (-8.0, 3.1, 4.0), (-20.0, 0.2, 9.0), (30.0, -3.4, 1.5)]
    arrays = step(leader_gap_m=7.1, **cars(*rows))
    plain = step(
        leader_gap_m=7.1,
        others_xy=[(x, y) for x, y, _ in rows],
        others_rel_speed=tuple(dv for _, _, dv in rows),
    )
    for name in ITEMS:
        assert item(name, plain) == item(name, arrays), name
    assert item("risk", plain) > 0 and math.isfinite(item("min_ttc_s", plain))
    assert math.isfinite(item("rear_ttc_s", plain))
