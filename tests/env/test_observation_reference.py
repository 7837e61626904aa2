"""The observation's fast paths against their first, plain implementations, bit for bit.

``surroundings`` and ``build_observation`` were rewritten for speed (plain floats, one
array each, clipping in float64 before the float32 rounding); the reference functions
below are the earlier code. Both run on the same random egos and cars, on both driving
sides: many cars (more than ``N_CARS`` in range), ties in distance, none, values far
beyond the clip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_rl_drive.env import observation as ob
from sumo_rl_drive.sim.bridge import CarState
from sumo_rl_drive.sim.cars import CAR_LENGTH_M
from sumo_rl_drive.vehicle.model import VehicleState


def reference_surroundings(ego, ego_length, ego_lane, cars):
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    rows = []
    half_car = CAR_LENGTH_M / 2
    for vid, car in cars.items():
        cx = car.x - half_car * math.cos(car.heading) - ego.x
        cy = car.y - half_car * math.sin(car.heading) - ego.y
        dist2 = cx * cx + cy * cy
        if dist2 <= ob.CAR_RANGE_M * ob.CAR_RANGE_M:
            rows.append(
                (dist2, vid, c * cx + s * cy, -s * cx + c * cy, car.speed - ego.speed, car.lane)
            )
    rows.sort()
    gap = math.inf
    for _, _, x, _, _, lane in rows:
        if lane == ego_lane and x > 0:
            gap = min(gap, x - (ego_length + CAR_LENGTH_M) / 2)
    rows = rows[: ob.N_CARS]
    n = len(rows)
    xy = np.array([[r[2], r[3]] for r in rows], dtype=float).reshape(n, 2)
    rel = np.array([r[4] for r in rows], dtype=float)
    return tuple(r[1] for r in rows), xy, rel, tuple(r[5] for r in rows), gap


def reference_observation(geometry, ego, proj, ids, xy, rel):
    side = 1.0 if geometry.lefthand else -1.0
    obs = np.zeros(ob.OBS_SIZE, dtype=np.float32)
    obs[0] = side * ob.wrap_angle(ego.yaw - proj.road_heading) / ob.HEADING_SCALE
    obs[1] = ego.v_x / ob.VX_SCALE
    obs[2] = side * ego.v_y / ob.VY_SCALE
    obs[3] = geometry.lane_offset(proj.d)
    rays = geometry.ray_distances(ego.x, ego.y, ego.yaw, ob.RAY_ANGLES, ob.RAY_RANGE_M, s=proj.s)
    obs[4 : 4 + ob.N_RAYS] = (rays if side > 0 else rays[::-1]) / ob.RAY_RANGE_M
    n = len(ids)
    if n:
        cars = np.zeros((n, 4))
        cars[:, 0] = 1.0
        cars[:, 1] = xy[:, 0] / ob.X_SCALE
        cars[:, 2] = side * xy[:, 1] / ob.Y_SCALE
        cars[:, 3] = rel / ob.REL_SPEED_SCALE
        obs[4 + ob.N_RAYS : 4 + ob.N_RAYS + 4 * n] = cars.ravel()
    np.clip(obs, -ob.OBS_CLIP, ob.OBS_CLIP, out=obs)
    return obs


def random_scene(g, rng: np.random.Generator, k: int):
    s = float(rng.uniform(0.0, g.length))
    d = float(rng.uniform(-4.0, 4.0))
    x, y, heading = g.point_at(s, d)
    yaw = heading + float(rng.normal(0.0, 0.2 if k % 4 else 1.5))
    speed = float(rng.uniform(0.0, 70.0 if k % 5 else 120.0))
    ego = VehicleState(x, y, yaw, speed, steer=float(rng.uniform(-0.6, 0.6)), cg_ratio=0.5)
    n = int(rng.integers(0, 25))
    cars = {}
    for i in range(n):
        cs = s + float(rng.normal(0.0, 90.0))
        cx, cy, ch = g.point_at(cs, float(rng.choice([-1.75, 1.75])) + float(rng.normal(0, 0.3)))
        if i % 7 == 3:  # far off the road, beyond the clip of y / Y_SCALE
            cx, cy = cx + float(rng.normal(0, 60)), cy + float(rng.normal(0, 60))
        cars[f"c{i}"] = CarState(cx, cy, ch, float(rng.uniform(0.0, 160.0)), int(rng.integers(2)))
    if n > 2 and k % 3 == 0:  # a tie in distance: the same car twice under two ids
        cars["a-twin"] = cars["c0"]
    return ego, int(rng.integers(2)), cars


@pytest.mark.parametrize("side", ["left", "right"])
def test_surroundings_and_observation_keep_every_bit(side, left_geometry, right_geometry):
    g = left_geometry if side == "left" else right_geometry
    rng = np.random.default_rng(5 if side == "left" else 6)
    for k in range(1500):
        ego, lane, cars = random_scene(g, rng, k)
        near = ob.surroundings(ego, 4.8, lane, cars)
        ids, xy, rel, lanes, gap = reference_surroundings(ego, 4.8, lane, cars)
        assert near.ids == ids and near.lanes == lanes
        assert near.xy.shape == xy.shape and near.xy.tobytes() == xy.tobytes()
        assert near.rel_speed.tobytes() == rel.tobytes()
        assert np.float64(near.leader_gap_m).tobytes() == np.float64(gap).tobytes()
        proj = g.project(ego.x, ego.y)
        got = ob.build_observation(g, ego, proj, near)
        want = reference_observation(g, ego, proj, ids, xy, rel)
        assert got.dtype == np.float32 and got.shape == (ob.OBS_SIZE,)
        assert got.tobytes() == want.tobytes(), (k, got - want)
