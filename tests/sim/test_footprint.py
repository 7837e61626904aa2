"""Footprints: oriented rectangles (cx, cy, heading, length, width), by hand."""

from __future__ import annotations

import math

import pytest

from sumo_rl_drive.sim.footprint import corners, lateral_extent, overlap

SQ = 2.0  # a 2 m × 2 m square: half extent 1 m


def box(x: float, y: float, heading: float = 0.0, length: float = SQ, width: float = SQ):
    return (x, y, heading, length, width)


def test_corners_axis_aligned_and_rotated():
    assert corners(0.0, 0.0, 0.0, 4.0, 2.0) == [(2.0, 1.0), (2.0, -1.0), (-2.0, -1.0), (-2.0, 1.0)]
    # heading 90°: the car's length lies along y
    got = corners(10.0, 5.0, math.pi / 2, 4.0, 2.0)
    expected = [(9.0, 7.0), (11.0, 7.0), (11.0, 3.0), (9.0, 3.0)]
    for (x, y), (ex, ey) in zip(got, expected, strict=True):
        assert (x, y) == pytest.approx((ex, ey), abs=1e-12)


def test_identical_and_contained_boxes_overlap():
    assert overlap(box(0, 0), box(0, 0))
    assert overlap(box(0, 0, length=10, width=10), box(1, 1))  # b inside a
    assert overlap(box(1, 1), box(0, 0, length=10, width=10))  # and the other way round


@pytest.mark.parametrize(
    ("b", "expected"),
    [
        (box(2.0, 0.0), True),  # touching front to back (max a = min b = 1): counts
        (box(2.001, 0.0), False),
        (box(0.0, 2.0), True),  # touching side by side
        (box(0.0, -2.001), False),
        (box(1.999, 1.999), True),  # corners just overlapping
        (box(2.0, 2.001), False),
    ],
)
def test_axis_aligned_squares(b, expected):
    assert overlap(box(0, 0), b) is expected
    assert overlap(b, box(0, 0)) is expected  # symmetric


def test_cars_nose_to_tail():
    """Ego 4.8 m × 1.8 m, car 5 m × 1.8 m: bumpers meet at centres 4.9 m apart (4.899 m
    overlaps, 4.95 m does not); the neighbour lane (3.5 m to the side) never touches."""
    ego = (0.0, 0.0, 0.0, 4.8, 1.8)
    assert overlap(ego, (4.899, 0.0, 0.0, 5.0, 1.8))
    assert not overlap(ego, (4.95, 0.0, 0.0, 5.0, 1.8))
    assert not overlap(ego, (0.0, 3.5, 0.0, 5.0, 1.8))
    assert overlap(ego, (0.0, 1.8, 0.0, 5.0, 1.8))


@pytest.mark.parametrize(("x", "expected"), [(2.40, True), (2.43, False)])
def test_diamond_next_to_a_square(x, expected):
    """A square turned 45° reaches √2 = 1.414 m from its centre along x: it meets the
    square at the origin (edge at x = 1) while x ≤ 1 + √2 = 2.414."""
    assert overlap(box(0, 0), box(x, 0.0, math.pi / 4)) is expected


def test_rotated_boxes_whose_bounding_boxes_overlap():
    """The diamond at (2.2, 2.2): its bounding box [0.79, 3.61]² overlaps the square
    [-1, 1]², but along the diagonal the square reaches √2 = 1.414 and the diamond starts
    at 2.2·√2 - 1 = 2.11, so the separating-axis test finds a gap."""
    assert not overlap(box(0, 0), box(2.2, 2.2, math.pi / 4))
    assert overlap(box(0, 0), box(1.6, 1.6, math.pi / 4))  # 1.6·√2 - 1 = 1.26 < 1.414


def test_heading_is_periodic():
    a = (0.0, 0.0, 0.3, 4.8, 1.8)
    for b in [(4.0, 1.0, 0.1, 5.0, 1.8), (4.0, 3.0, -0.2, 5.0, 1.8), (6.0, 0.0, 0.0, 5.0, 1.8)]:
        turned = (b[0], b[1], b[2] + 2 * math.pi, b[3], b[4])
        assert overlap(a, b) == overlap(a, turned)


@pytest.mark.parametrize(
    ("d", "heading_error", "expected"),
    [
        (0.0, 0.0, (-0.9, 0.9)),  # half the width
        (1.75, 0.0, (0.85, 2.65)),
        (0.0, math.pi / 2, (-2.4, 2.4)),  # across the road: half the length
        # 30°: 2.4·sin 30° + 0.9·cos 30° = 1.2 + 0.7794 = 1.9794
        (0.5, math.radians(30), (0.5 - 1.9794, 0.5 + 1.9794)),
        (0.5, -math.radians(30), (0.5 - 1.9794, 0.5 + 1.9794)),
    ],
)
def test_lateral_extent(d, heading_error, expected):
    lo, hi = lateral_extent(d, heading_error, 4.8, 1.8)
    assert (lo, hi) == pytest.approx(expected, abs=1e-4)


def test_lateral_extent_matches_the_corners():
    """The extreme corners of a footprint at (0, d), heading e, have y = d ± half."""
    for e in (0.0, 0.2, -0.7, 1.3):
        ys = [y for _, y in corners(0.0, 1.0, e, 4.8, 1.8)]
        assert lateral_extent(1.0, e, 4.8, 1.8) == pytest.approx((min(ys), max(ys)))
