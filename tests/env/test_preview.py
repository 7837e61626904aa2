"""The curvature preview (env/preview.py) on hand-built roads: values derived by hand."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from sumo_rl_drive.env.observation import OBS_SIZE, mirror_observation
from sumo_rl_drive.env.preview import (
    PREVIEW_RADIUS_REF_M,
    CurvaturePreview,
    preview_edges,
    preview_size,
)
from sumo_rl_drive.sim.road import RoadGeometry


def _road(points: np.ndarray, lefthand: bool = True) -> RoadGeometry:
    return RoadGeometry(points, 6.0, lefthand, [], [])


def _circle(radius: float, clockwise: bool = False, n: int = 720) -> RoadGeometry:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False) * (-1 if clockwise else 1)
    return _road(np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1))


def _stadium(radius: float, straight: float) -> RoadGeometry:
    """Counter-clockwise: a straight from (0, -R) to (L, -R), a half circle, back, a half
    circle; s = 0 at the first straight's start."""
    t = np.linspace(0.0, straight, 200, endpoint=False)
    a = np.linspace(-math.pi / 2, math.pi / 2, 400, endpoint=False)
    parts = [
        np.stack([t, np.full_like(t, -radius)], axis=1),
        np.stack([straight + radius * np.cos(a), radius * np.sin(a)], axis=1),
        np.stack([straight - t, np.full_like(t, radius)], axis=1),
        np.stack([-radius * np.cos(a), -radius * np.sin(a)], axis=1),
    ]
    return _road(np.concatenate(parts))


EDGES = np.array([0.0, 10.0, 50.0, 200.0])


@pytest.mark.parametrize("radius", [15.0, 60.0, 500.0])
def test_a_circle_shows_its_radius_in_every_window(radius: float) -> None:
    values = CurvaturePreview(_circle(radius), EDGES).values(37.0)
    # the polygon's length, not 2πR, closes the turn of 2π (720 chords: 6e-6 shorter)
    expected = math.sqrt(PREVIEW_RADIUS_REF_M / radius)
    assert values == pytest.approx([expected] * 3, rel=1e-4)


def test_turning_right_and_right_hand_traffic_flip_the_sign() -> None:
    left = CurvaturePreview(_circle(60.0), EDGES).values(5.0)
    right = CurvaturePreview(_circle(60.0, clockwise=True), EDGES).values(5.0)
    assert right == pytest.approx([-v for v in left], rel=1e-4)
    right_hand = CurvaturePreview(_road(_circle(60.0).centre, lefthand=False), EDGES)
    assert right_hand.values(5.0) == pytest.approx([-v for v in left], rel=1e-4)


def test_windows_see_the_straight_then_the_curve() -> None:
    road = _stadium(radius=50.0, straight=300.0)  # the first curve: s = 300 to 300 + 50π
    preview = CurvaturePreview(road, np.array([0.0, 100.0, 200.0, 250.0, 300.0, 400.0]))
    v = preview.values(100.0)  # windows [100, 200], [200, 300], [300, 350], ... [400, 500]
    arc = math.sqrt(PREVIEW_RADIUS_REF_M / 50.0)
    # on the straight: ~0 (the road heading turns over the segment before a joint, 1.5 m)
    assert v[:2] == pytest.approx([0.0, 0.0], abs=0.03)
    assert v[2:4] == pytest.approx([arc, arc], rel=5e-3)
    # [400, 500] holds 50π - 100 = 57.1 m of the curve: the mean curvature is 0.571 of it
    assert v[4] == pytest.approx(arc * math.sqrt((50 * math.pi - 100) / 100), rel=5e-3)
    straddle = CurvaturePreview(road, np.array([0.0, 50.0])).values(275.0)  # [275, 325]
    assert straddle[0] == pytest.approx(arc * math.sqrt(0.5), rel=5e-3)


def test_windows_beyond_the_lap_wrap_around() -> None:
    road = _stadium(radius=50.0, straight=300.0)
    one = CurvaturePreview(road, np.array([0.0, 50.0])).values(275.0)
    later = CurvaturePreview(road, np.array([road.length, road.length + 50.0])).values(275.0)
    assert later == pytest.approx(one, rel=1e-6)
    at_end = CurvaturePreview(road, np.array([0.0, 50.0])).values(road.length - 25.0)
    arc = math.sqrt(PREVIEW_RADIUS_REF_M / 50.0)
    assert at_end[0] == pytest.approx(arc * math.sqrt(0.5), rel=5e-3)  # 25 m of curve
    assert preview_later_lap(road) == pytest.approx(one, rel=1e-6)


def preview_later_lap(road: RoadGeometry) -> list[float]:
    """The preview of s = 275 m, two laps on."""
    return CurvaturePreview(road, np.array([0.0, 50.0])).values(2 * road.length + 275.0)


@pytest.mark.parametrize(
    ("edges", "message"),
    [
        ([100.0], "must list 2 to 33 edges (got 1)"),
        (list(range(40)), "must list 2 to 33 edges (got 40)"),
        ([0.0, 50.0, 50.0], "must ascend strictly"),
        ([0.0, 1200.0], "within [0, 1000] m"),
        ([-1.0, 10.0], "within [0, 1000] m"),
    ],
)
def test_bad_edges_say_what_is_wrong(edges: list[float], message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        preview_edges(edges)


def test_no_preview_adds_nothing() -> None:
    assert preview_edges(None) is None
    assert preview_size(None) == 0
    assert preview_size([0, 10, 30]) == 2


def test_the_mirror_image_negates_the_preview() -> None:
    obs = np.random.default_rng(1).standard_normal((3, OBS_SIZE + 4)).astype(np.float32)
    mirrored = mirror_observation(obs)
    np.testing.assert_array_equal(mirrored[:, OBS_SIZE:], -obs[:, OBS_SIZE:])
    np.testing.assert_array_equal(mirror_observation(mirrored), obs)
