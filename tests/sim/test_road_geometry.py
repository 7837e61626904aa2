"""RoadGeometry on the shipped rings, against values derived by hand from the ring's design.

The ring (``sumo_rl_drive.sim.network``): the south straight runs along y = -200 from x = 0 to
x = s = (1770 - 2π·200)/2 = 256.681 m, driven towards +x; the east semicircle is centred
at (256.681, 0), the west one at (0, 0), both of centreline radius 200 m; lanes are 3.5 m
wide, so lane centres lie 1.75 m and the road edges 3.5 m either side of the centreline.
Travel is counterclockwise, so "left of travel" (d > 0) is the inside of the ring.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_rl_drive.sim.network import RingSpec, build_network
from sumo_rl_drive.sim.road import RoadGeometry

R = 200.0  # centreline radius [m]
HALF = 3.5  # road half width [m]
STRAIGHT = (1770.0 - 2 * math.pi * R) / 2  # 256.681 m
EAST_C = (STRAIGHT, 0.0)  # centre of the east curve
RAYS = np.deg2rad(np.arange(-90.0, 91.0, 20.0))  # the observation's ten rays


def circle_hit(p: tuple[float, float], yaw: float, centre: tuple[float, float], r: float) -> float:
    """Distance along the ray from ``p`` at ``yaw`` to its far crossing of a circle."""
    ux, uy = math.cos(yaw), math.sin(yaw)
    ox, oy = p[0] - centre[0], p[1] - centre[1]
    b = ox * ux + oy * uy
    return -b + math.sqrt(b * b - (ox * ox + oy * oy - r * r))


def circle_first_hit(p: tuple[float, float], yaw: float, centre: tuple[float, float], r: float):
    """Distance to the near crossing of a circle, or None if the ray misses it."""
    ux, uy = math.cos(yaw), math.sin(yaw)
    ox, oy = p[0] - centre[0], p[1] - centre[1]
    b = ox * ux + oy * uy
    disc = b * b - (ox * ox + oy * oy - r * r)
    return None if disc < 0 else -b - math.sqrt(disc)


# ---------------------------------------------------------------------------- length


@pytest.mark.parametrize("side", ["left", "right"])
def test_shipped_centreline_is_1770_m(side, left_geometry, right_geometry):
    g = left_geometry if side == "left" else right_geometry
    assert g.length == pytest.approx(1770.0, abs=1.0)
    assert g.lefthand is (side == "left")
    # four edges in driving order, straights 256.68 m and semicircles π·200 m long
    spans = {sp.edge_id: sp.s_end - sp.s_start for sp in g.spans}
    assert [sp.edge_id for sp in g.spans] == ["south", "east", "north", "west"]
    assert spans["south"] == pytest.approx(STRAIGHT, abs=0.5)
    assert spans["north"] == pytest.approx(STRAIGHT, abs=0.5)
    assert spans["east"] == pytest.approx(math.pi * R, abs=0.6)
    assert spans["west"] == pytest.approx(math.pi * R, abs=0.6)


@pytest.mark.sumo
@pytest.mark.parametrize("side", ["left", "right"])
def test_fresh_ring_with_radius_150(side, tmp_path):
    net = build_network(RingSpec(radius_m=150), side, tmp_path)
    assert net.parent == tmp_path and net.name == f"ring-r150-{side}hand.net.xml"
    g = RoadGeometry.from_net_file(net)
    assert g.length == pytest.approx(1770.0, abs=1.0)
    assert g.lefthand is (side == "left")
    straight = (1770.0 - 2 * math.pi * 150) / 2  # 413.76 m
    spans = {sp.edge_id: sp.s_end - sp.s_start for sp in g.spans}
    assert spans["south"] == pytest.approx(straight, abs=0.5)
    assert spans["north"] == pytest.approx(straight, abs=0.5)
    assert spans["east"] == pytest.approx(math.pi * 150, abs=0.6)
    # the curve's apex: the east curve is centred at (straight, 0)
    p = g.project(straight + 150.0, 0.0)
    assert p.d == pytest.approx(0.0, abs=0.1)
    assert p.road_heading == pytest.approx(math.pi / 2, abs=0.03)


# ---------------------------------------------------------------------------- project


def test_project_on_the_south_straight(left_geometry):
    g = left_geometry
    x0 = g.point_at(0.0)[0]  # where s = 0 lies on the south straight
    assert abs(x0) < 0.5 and g.point_at(0.0)[1] == pytest.approx(-200.0)
    for x in (10.0, 100.0, 250.0):
        centre = g.project(x, -200.0)
        assert centre.s == pytest.approx(x - x0, abs=1e-6)
        assert centre.d == pytest.approx(0.0, abs=1e-9)
        assert centre.road_heading == pytest.approx(0.0, abs=1e-9)
        assert g.project(x, -198.25).d == pytest.approx(+1.75, abs=1e-9)  # left of travel
        assert g.project(x, -201.75).d == pytest.approx(-1.75, abs=1e-9)
        assert g.project(x, -200.0 + 5.0).d == pytest.approx(5.0, abs=1e-9)  # off the road
    assert isinstance(g.project(100.0, -200.0).s, float)


@pytest.mark.parametrize("phi", [-math.pi / 2 + 0.3, -0.5, 0.0, 1.0, math.pi / 2 - 0.3])
@pytest.mark.parametrize("delta", [-3.0, -1.75, 0.0, 1.75, 3.0])
def test_project_on_the_east_curve(left_geometry, phi, delta):
    """A point at radius 200 + delta from the curve centre: d = -delta (outside is right
    of travel), s = s(curve start) + 200·(phi + π/2), heading = tangent phi + π/2."""
    g = left_geometry
    r = R + delta
    p = g.project(EAST_C[0] + r * math.cos(phi), EAST_C[1] + r * math.sin(phi))
    x0 = g.point_at(0.0)[0]
    # the polygon (64 chords per semicircle) lies up to 200·(1 - cos(π/128)) = 0.06 m inside
    assert p.d == pytest.approx(-delta, abs=0.1)
    assert p.s == pytest.approx(STRAIGHT - x0 + R * (phi + math.pi / 2), abs=0.2)
    # the heading runs linearly between vertex tangents: exact on the polygon's circle,
    # up to the projection's foot being off the true arc by the 0.06 m sagitta
    assert p.road_heading == pytest.approx(phi + math.pi / 2, abs=2e-3)


def test_project_on_the_west_curve(left_geometry):
    g = left_geometry
    p = g.project(-200.0, 0.0)  # the west apex, half way round the west curve
    x0 = g.point_at(0.0)[0]
    s_west = 2 * STRAIGHT + math.pi * R - x0  # start of the west curve
    assert p.s == pytest.approx(s_west + math.pi * R / 2, abs=0.5)
    assert p.d == pytest.approx(0.0, abs=0.1)
    assert p.road_heading == pytest.approx(-math.pi / 2, abs=0.03)


def test_project_across_the_edge_joint(left_geometry):
    """The south edge ends at x = 256.54, a junction piece runs to x = 256.8: s is
    continuous through it."""
    g = left_geometry
    base = g.project(250.0, -200.0).s
    for x in (256.3, 256.5, 256.6, 256.7, 256.8):
        p = g.project(x, -200.0)
        assert p.s - base == pytest.approx(x - 250.0, abs=0.01)
        assert p.d == pytest.approx(0.0, abs=1e-3)


def test_wrap_around(left_geometry):
    g = left_geometry
    length = g.length
    before = g.project(-0.5, -200.0)  # just before s = 0, on the west junction piece
    after = g.project(0.5, -200.0)
    assert before.s == pytest.approx(length - 0.5 - g.point_at(0.0)[0] + 0.0, abs=0.05)
    assert after.s < 1.0
    assert g.ring_delta(before.s, after.s) == pytest.approx(1.0, abs=0.01)
    assert g.ring_delta(after.s, before.s) == pytest.approx(-1.0, abs=0.01)
    assert g.ring_delta(length - 1.0, 1.0) == pytest.approx(2.0)
    assert g.ring_delta(1.0, length - 1.0) == pytest.approx(-2.0)
    assert g.ring_delta(0.0, length / 2 - 1.0) == pytest.approx(length / 2 - 1.0)
    assert g.ring_delta(0.0, length / 2 + 1.0) == pytest.approx(-(length / 2 - 1.0))
    # s just below the length and just above 0 are 2 cm apart on the ground
    xa, ya, _ = g.point_at(length - 0.01)
    xb, yb, _ = g.point_at(0.01)
    assert math.hypot(xb - xa, yb - ya) == pytest.approx(0.02, abs=1e-6)
    assert g.point_at(length + 5.0)[:2] == pytest.approx(g.point_at(5.0)[:2])


@settings(max_examples=300, deadline=None, database=None)
@given(s=st.floats(0.0, 1769.8), d=st.floats(-3.5, 3.5))
def test_point_at_project_round_trip(left_geometry, s, d):
    g = left_geometry
    x, y, heading = g.point_at(s, d)
    p = g.project(x, y)
    # chords of 9.8 m turning by π/64: near a vertex the inside point may project onto the
    # neighbouring chord, off by at most |d|·sin(π/64) along and |d|·(1 - cos) across; where
    # a curve meets its junction piece the two chords beside a vertex turn by up to ~1.05·π/64
    assert g.ring_delta(s, p.s) == pytest.approx(0.0, abs=0.2)
    assert p.d == pytest.approx(d, abs=0.02)
    assert math.cos(p.road_heading - heading) > math.cos(1.1 * math.pi / 64)


def test_edge_position(left_geometry):
    g = left_geometry
    x0 = g.point_at(0.0)[0]
    assert g.edge_position(100.0) == ("south", pytest.approx(100.0, abs=0.05))
    east = g.spans[1]
    edge, pos = g.edge_position((east.s_start + east.s_end) / 2)
    assert edge == "east" and pos == pytest.approx(east.lane_length / 2, abs=1e-6)
    west = g.spans[3]
    edge, pos = g.edge_position(g.length - 1.0 + g.length)  # wraps to s = length - 1
    # the west edge ends 0.27 m before s = length (junction piece): 0.73 m before its end
    to_end = west.s_end - (g.length - 1.0)
    assert to_end == pytest.approx(0.725, abs=0.01)
    assert edge == "west" and pos == pytest.approx(west.lane_length - to_end, abs=0.01)
    # inside a junction piece: the next edge's start
    assert g.edge_position(g.spans[0].s_end + 0.1) == ("east", 0.0)
    assert x0 > 0


# ---------------------------------------------------------------------------- lanes


def test_lane_offset_left_hand(left_geometry):
    """Left-hand traffic: lane 0 (traveling) is left of travel, at y = -198.25 on the
    south straight; p = -0.5 there, +0.5 in the passing lane, ±1 at the edges."""
    g = left_geometry
    assert g.lane_centre_d(0) == pytest.approx(+1.75)
    assert g.lane_centre_d(1) == pytest.approx(-1.75)
    assert g.lane_offset(g.project(100.0, -198.25).d) == pytest.approx(-0.5)
    assert g.lane_offset(g.project(100.0, -201.75).d) == pytest.approx(+0.5)
    assert g.lane_offset(+3.5) == pytest.approx(-1.0)
    assert g.lane_offset(-3.5) == pytest.approx(+1.0)
    assert g.lane_offset(0.0) == 0.0
    # the lane shapes agree: lane 0 of the south edge lies at y = -198.25
    assert g.lane_shapes[0][0][1] == pytest.approx(-198.25)


def test_lane_offset_right_hand(right_geometry):
    g = right_geometry
    assert g.lane_centre_d(0) == pytest.approx(-1.75)
    assert g.lane_centre_d(1) == pytest.approx(+1.75)
    assert g.lane_offset(g.project(100.0, -201.75).d) == pytest.approx(-0.5)
    assert g.lane_offset(g.project(100.0, -198.25).d) == pytest.approx(+0.5)
    assert g.lane_offset(-3.5) == pytest.approx(-1.0)
    assert g.lane_shapes[0][0][1] == pytest.approx(-201.75)


@pytest.mark.parametrize("lane", [0, 1])
def test_lane_centre_on_a_curve(left_geometry, lane):
    g = left_geometry
    s = g.spans[1].s_start + 200.0  # on the east curve
    x, y, _ = g.point_at(s, g.lane_centre_d(lane))
    radius = math.hypot(x - EAST_C[0], y - EAST_C[1])
    # left-hand: the traveling lane is the inner one (radius 198.25), passing 201.75
    assert radius == pytest.approx(198.25 if lane == 0 else 201.75, abs=0.1)
    assert g.lane_offset(g.project(x, y).d) == pytest.approx(-0.5 if lane == 0 else 0.5, abs=1e-3)


# ---------------------------------------------------------------------------- rays


def test_rays_on_a_straight_from_the_centreline(left_geometry):
    """Heading along the road at d = 0: a ray at angle θ meets an edge 3.5 m away
    after 3.5/|sin θ|."""
    g = left_geometry
    got = g.ray_distances(100.0, -200.0, 0.0, RAYS, 200.0)
    expected = HALF / np.abs(np.sin(RAYS))
    np.testing.assert_allclose(got, expected, atol=1e-6)
    assert got[0] == pytest.approx(3.5) and got[-1] == pytest.approx(3.5)  # ±90°
    assert got[4] == pytest.approx(3.5 / math.sin(math.radians(10)))  # -10°: 20.16 m
    assert got[3] == pytest.approx(7.0)  # -30°


def test_rays_on_a_straight_from_the_traveling_lane(left_geometry):
    """At the traveling lane's centre (d = +1.75): 1.75 m to the left edge, 5.25 m to the
    right edge (over the passing lane)."""
    g = left_geometry
    got = g.ray_distances(100.0, -198.25, 0.0, RAYS, 200.0)
    to_edge = np.where(RAYS > 0, 1.75, 5.25)
    np.testing.assert_allclose(got, to_edge / np.abs(np.sin(RAYS)), atol=1e-6)
    # the 10° ray to the left: 1.75 / sin 10° = 10.08 m
    assert got[5] == pytest.approx(10.078, abs=1e-3)


def test_ray_along_the_road_is_capped(left_geometry):
    """A ray along y = -200 leaves the straight at x = 256.68 and meets the outer edge
    (radius 203.5) sqrt(203.5² - 200²) = 37.58 m further."""
    g = left_geometry
    ahead = np.array([0.0])
    reach = STRAIGHT + math.sqrt(203.5**2 - 200.0**2)  # x of the hit: 294.26 m
    assert g.ray_distances(100.0, -200.0, 0.0, ahead, 500.0)[0] == pytest.approx(
        reach - 100.0, abs=0.3
    )
    assert g.ray_distances(50.0, -200.0, 0.0, ahead, 200.0)[0] == 200.0  # 244 m: capped
    assert g.ray_distances(100.0, -200.0, 0.0, ahead, 100.0)[0] == 100.0
    # pointing off the road into the grass, away from the ring: nothing to hit
    assert g.ray_distances(100.0, -210.0, -math.pi / 2, ahead, 200.0)[0] == 200.0


def test_rays_at_the_start_of_a_curve(left_geometry):
    """From the centreline at the start of the east curve, heading +x (the tangent):
    the 10° ray to the left passes the inner edge (200·cos 10° = 196.96 > 196.5) and
    meets the outer edge after 200·sin 10° + sqrt((200·sin 10°)² + 203.5² - 200²)
    = 85.9 m; the 30° ray meets the inner edge after 100 - sqrt(100² - 200² + 196.5²)
    = 7.2 m; the -10° ray meets the outer edge after 16.4 m."""
    g = left_geometry
    x, y, _ = g.point_at(g.spans[1].s_start)
    assert (x, y) == pytest.approx((STRAIGHT, -200.0), abs=0.2)
    angles = np.deg2rad([10.0, 30.0, -10.0])
    got = g.ray_distances(x, y, 0.0, angles, 200.0)
    assert circle_first_hit((x, y), math.radians(10), EAST_C, 196.5) is None
    assert got[0] == pytest.approx(circle_hit((x, y), math.radians(10), EAST_C, 203.5), abs=0.3)
    assert got[0] == pytest.approx(85.9, abs=0.5)
    assert got[1] == pytest.approx(
        circle_first_hit((x, y), math.radians(30), EAST_C, 196.5), abs=0.2
    )
    assert got[1] == pytest.approx(7.2, abs=0.2)
    assert got[2] == pytest.approx(circle_hit((x, y), math.radians(-10), EAST_C, 203.5), abs=0.3)
    # on the straight the 10° ray would have met the left edge after 20.2 m
    assert got[0] > 3.5 / math.sin(math.radians(10))


@settings(max_examples=200, deadline=None, database=None)
@given(
    s=st.floats(0.0, 1769.8),
    d=st.floats(-3.4, 3.4),
    heading_error=st.floats(-0.6, 0.6),
)
def test_windowed_ray_search_agrees_with_the_full_search(left_geometry, s, d, heading_error):
    g = left_geometry
    x, y, heading = g.point_at(s, d)
    yaw = heading + heading_error
    full = g.ray_distances(x, y, yaw, RAYS, 200.0)
    windowed = g.ray_distances(x, y, yaw, RAYS, 200.0, s=g.project(x, y).s)
    np.testing.assert_allclose(windowed, full, atol=1e-9)
    assert np.all(full > 0) and np.all(full <= 200.0)


def test_not_a_net_file_is_a_config_error(tmp_path):
    from sumo_rl_drive.errors import ConfigError

    with pytest.raises(ConfigError, match="not found"):
        RoadGeometry.from_net_file(tmp_path / "missing.net.xml")
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net version='1.20'><edge id='x'", encoding="utf-8")
    with pytest.raises(ConfigError, match="bad.net.xml: not a readable SUMO network"):
        RoadGeometry.from_net_file(bad)


def test_curvature_is_zero_on_straights_and_one_over_r_on_curves(left_geometry):
    g = left_geometry
    assert g.curvature(100.0) == pytest.approx(0.0, abs=1e-9)  # south straight
    # mid east curve: the circle through three centreline points 15 m apart; points on
    # the 64-chord polygon lie up to 0.06 m inside the arc, so allow 12 %
    mid_curves = [g.curvature(s) for s in np.arange(300.0, 840.0, 3.7)]
    assert all(k == pytest.approx(1 / R, rel=0.12) for k in mid_curves)
    assert np.mean(mid_curves) == pytest.approx(1 / R, rel=0.02)


def test_road_heading_has_no_jumps_at_the_vertices(left_geometry):
    """Along the east curve the heading grows at 1/R per metre, without chord steps."""
    g = left_geometry
    ss = np.arange(300.0, 840.0, 0.5)
    headings = np.unwrap([g.point_at(float(s))[2] for s in ss])
    assert np.diff(headings) == pytest.approx(0.5 / R, rel=0.05)


def test_curvature_table_is_one_over_r_on_curves_and_ramps_at_the_joints(left_geometry):
    g = left_geometry
    s, k = g.curvature_table()
    assert s[0] == 0.0 and s[-1] < g.length and np.all(np.diff(s) <= 1.0 + 1e-9)

    def at(v: float) -> float:
        return float(np.interp(v, s, k, period=g.length))

    x0 = g.point_at(0.0)[0]
    curve_start = STRAIGHT - x0  # s of the east curve's start
    assert at(100.0) == pytest.approx(0.0, abs=1e-9)  # south straight
    assert at(curve_start - 6.0) == pytest.approx(0.0, abs=1e-9)  # before the ramp
    assert 0.0 < at(curve_start) < 1 / R  # on the ramp
    mid = k[(s > curve_start + 15.0) & (s < curve_start + math.pi * R - 15.0)]
    assert mid == pytest.approx(1 / R, rel=0.02)  # no 12 % chord pattern as in curvature()
    assert at(g.length - 1e-6) == pytest.approx(at(0.0), abs=1e-6)  # closed


@settings(max_examples=300, deadline=None, database=None)
@given(
    s=st.floats(0.0, 1769.8),
    d=st.floats(-6.0, 6.0),
    off=st.one_of(st.floats(-5.0, 5.0), st.floats(300.0, 1400.0)),
)
def test_project_near_a_hint_equals_the_full_search(left_geometry, s, d, off):
    """A hint a few metres off gives the same projection; one far away (a stale hint
    after a reset) falls back to the full search and still gives the same answer."""
    g = left_geometry
    x, y, _ = g.point_at(s, d)
    assert g.project(x, y, near_s=s + off) == g.project(x, y)
