"""RoadGeometry's fast paths against their first, plain implementations, bit for bit.

``ray_distances`` and the local ``project`` (a search near a hint) were rewritten for
speed (fewer numpy calls, plain floats); every value they return must keep its bits.
The reference functions below are the earlier code, kept verbatim apart from reading the
geometry's public arrays, and both are run on the same random points: on and off the
road, any heading, with and without a ring coordinate, rays through edge vertices.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_rl_drive.sim.road import LOCAL_SEARCH_MAX_D_M, RoadGeometry

RAYS = np.deg2rad(np.arange(-90.0, 91.0, 20.0))  # the observation's ten rays


def reference_ray_distances(
    g: RoadGeometry,
    x: float,
    y: float,
    yaw: float,
    angles: np.ndarray,
    max_range: float,
    s: float | None = None,
) -> np.ndarray:
    """The first ``RoadGeometry.ray_distances``: every (ray, edge segment) pair of the
    window as (R, M) arrays."""
    start = np.stack(g.edges)  # (2, N, 2)
    vec = np.roll(start, -1, axis=1) - start
    edge_px, edge_py = (np.tile(start[..., j], (1, 3)) for j in (0, 1))
    edge_ex, edge_ey = (np.tile(vec[..., j], (1, 3)) for j in (0, 1))
    cum_ext = np.concatenate([g.cum_s - g.length, g.cum_s, g.cum_s + g.length])
    n = len(g.centre)
    if s is None:
        lo, hi = n, 2 * n
    else:
        lo = int(np.searchsorted(cum_ext, s - max_range / 4)) - 1
        hi = int(np.searchsorted(cum_ext, s + max_range)) + 1
    ex = edge_ex[:, lo:hi].ravel()
    ey = edge_ey[:, lo:hi].ravel()
    ox = (edge_px[:, lo:hi] - x).ravel()
    oy = (edge_py[:, lo:hi] - y).ravel()
    ang = yaw + angles
    ux, uy = np.cos(ang)[:, None], np.sin(ang)[:, None]
    denom = ux * ey - uy * ex
    parallel = np.abs(denom) <= 1e-12
    denom[parallel] = 1.0
    t = (ox * ey - oy * ex) / denom
    along = (ox * uy - oy * ux) / denom
    miss = parallel | (t < 0) | (along < 0) | (along > 1)
    t[miss] = max_range
    return np.minimum(t.min(axis=1), max_range)


def reference_project(g: RoadGeometry, x: float, y: float, near_s: float | None = None):
    """The first ``RoadGeometry.project``: (s, d, road heading)."""
    centre, seg_dir, seg_vec = g.centre.tolist(), g.seg_dir.tolist(), g.seg_vec.tolist()
    seg_len, cum_s = g.seg_len.tolist(), g.cum_s.tolist()
    n = len(centre)

    def projection(i: int, rx: float, ry: float, t: float) -> tuple[float, float, float]:
        ux, uy = seg_dir[i]
        vx, vy = seg_vec[i]
        cross = ux * ry - uy * rx
        dist = math.hypot(rx - t * vx, ry - t * vy)
        s = (cum_s[i] + t * seg_len[i]) % g.length
        heading = g._heading_list[i] - g._half_turn_in[i] * (1.0 - t) + g._half_turn_out[i] * t
        return s, math.copysign(dist, cross), heading

    if near_s is not None:
        k = int(np.searchsorted(g.cum_s, near_s % g.length, side="right")) - 1
        best = None
        for i in sorted((k + j) % n for j in range(-2, 3)):
            ux, uy = seg_dir[i]
            rx, ry = x - centre[i][0], y - centre[i][1]
            t = (rx * ux + ry * uy) / seg_len[i]
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            vx, vy = seg_vec[i]
            px, py = rx - t * vx, ry - t * vy
            dist2 = px * px + py * py
            if best is None or dist2 < best[0]:
                best = (dist2, i, rx, ry, t)
        assert best is not None
        dist2, i, rx, ry, t = best
        if not ((i - k) % n in (2, n - 2) or dist2 > LOCAL_SEARCH_MAX_D_M**2):
            return projection(i, rx, ry, t)
    rx = x - g.centre[:, 0]
    ry = y - g.centre[:, 1]
    t = np.clip((rx * g.seg_dir[:, 0] + ry * g.seg_dir[:, 1]) / g.seg_len, 0.0, 1.0)
    px = rx - t * g.seg_vec[:, 0]
    py = ry - t * g.seg_vec[:, 1]
    i = int(np.argmin(px * px + py * py))
    return projection(i, float(rx[i]), float(ry[i]), float(t[i]))


def bits(values: object) -> bytes:
    return np.asarray(values, dtype=np.float64).tobytes()


def random_poses(g: RoadGeometry, rng: np.random.Generator, n: int) -> list[tuple[float, ...]]:
    """(x, y, yaw, s) on and off the road, mostly along it, some in any direction; a
    quarter aimed so that one ray passes through an edge vertex."""
    poses = []
    for k in range(n):
        s = float(rng.uniform(0.0, g.length))
        d = float(rng.uniform(-5.0, 5.0))
        x, y, heading = g.point_at(s, d)
        yaw = heading + float(rng.normal(0.0, 0.3)) if k % 5 else float(rng.uniform(-4.0, 4.0))
        if k % 4 == 0:  # a ray through a vertex of an edge ahead
            e, i = int(rng.integers(2)), int(rng.integers(len(g.centre)))
            vx, vy = g.edges[e][i]
            if math.hypot(vx - x, vy - y) < 150.0:
                yaw = math.atan2(vy - y, vx - x) - float(RAYS[int(rng.integers(len(RAYS)))])
        poses.append((x, y, yaw, s))
    return poses


@pytest.mark.parametrize("side", ["left", "right"])
def test_ray_distances_keep_every_bit(side: str, left_geometry, right_geometry) -> None:
    g = left_geometry if side == "left" else right_geometry
    rng = np.random.default_rng(1 if side == "left" else 2)
    for x, y, yaw, _ in random_poses(g, rng, 1500):
        ring_s = g.project(x, y).s
        for kwargs in ({"s": ring_s}, {}):
            got = g.ray_distances(x, y, yaw, RAYS, 200.0, **kwargs)
            want = reference_ray_distances(g, x, y, yaw, RAYS, 200.0, **kwargs)
            assert got.dtype == want.dtype and got.shape == want.shape
            assert got.tobytes() == want.tobytes(), (x, y, yaw, kwargs, got, want)
    # other ray sets and ranges, as the tests of the rays use them
    for x, y, yaw, s in random_poses(g, rng, 200):
        for angles, reach in (
            (np.array([0.0]), 500.0),
            (np.deg2rad([10.0, 30.0, -10.0]), 100.0),
            (RAYS, 2.0),
        ):
            got = g.ray_distances(x, y, yaw, angles, reach, s=s)
            assert (
                got.tobytes() == reference_ray_distances(g, x, y, yaw, angles, reach, s).tobytes()
            )


@pytest.mark.parametrize("side", ["left", "right"])
def test_project_keeps_every_bit(side: str, left_geometry, right_geometry) -> None:
    g = left_geometry if side == "left" else right_geometry
    rng = np.random.default_rng(3 if side == "left" else 4)
    for x, y, _, s in random_poses(g, rng, 3000):
        hint = s + float(rng.choice([rng.normal(0.0, 3.0), rng.uniform(-30.0, 30.0)]))
        for near_s in (hint, None, s + 900.0):
            got = g.project(x, y, near_s)
            assert bits(got) == bits(reference_project(g, x, y, near_s)), (x, y, near_s)


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_edge_search_answers_for_poses_on_the_road(side, left_geometry, right_geometry):
    """The fast search (not the every-pair fallback) serves a car on the road: else the
    rays keep their values but lose their speed."""
    from bisect import bisect_left, bisect_right

    g = left_geometry if side == "left" else right_geometry
    assert g._rays.ok
    rng = np.random.default_rng(9)
    answered = 0
    for _ in range(500):
        x, y, heading = g.point_at(float(rng.uniform(0.0, g.length)), float(rng.uniform(-3, 3)))
        yaw = heading + float(rng.normal(0.0, 0.1))
        s = g.project(x, y).s
        ang = yaw + RAYS
        lo = bisect_left(g._cum_ext_list, s - 50.0) - 1
        hi = bisect_left(g._cum_ext_list, s + 200.0) + 1
        k = bisect_right(g._cum_s_list, s) - 1
        found = g._rays.cast(x, y, np.cos(ang).tolist(), np.sin(ang).tolist(), 200.0, k, lo, hi)
        answered += found is not None
    assert answered >= 480
