"""The observation vector (docs/design.md, Observation; after the paper's Table 1) and its scaling.

Layout (``OBS_SIZE`` = 54 floats, each scaled to about [-1, 1] and clipped to ±``OBS_CLIP``):

==========  =====  ==============================================  ===================
slice       count  item                                            scaling
==========  =====  ==============================================  ===================
[0]         1      heading error (ego heading − road heading)      / 0.1 rad
[1:3]       2      v_x, v_y in the ego's local frame               / 40 m/s, / 5 m/s
[3]         1      track position p (-1 traveling-side edge, +1)   as is
[4:14]      10     road-edge distance along rays −90°…+90° by 20°  / 200 m (capped)
[14:54]     4×10   nearest cars ≤ 200 m, by distance: presence,    1/0, / 100 m, / 7 m
                   x, y (ego frame, centre to centre), relative    (2 lanes), / 20 m/s
                   speed (theirs − ego's); empty slots all zero
==========  =====  ==============================================  ===================

The lateral axis is the driving side's: in right-hand traffic every lateral quantity
(heading error, v_y, car y, the ray order) is mirrored, so that the passing lane lies to
the right as in the paper's left-hand traffic and one policy drives on both sides (the
env mirrors the lateral action to match). In left-hand traffic nothing changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sumo_rl_drive.sim.bridge import CarState
from sumo_rl_drive.sim.cars import CAR_LENGTH_M
from sumo_rl_drive.sim.road import Projection, RoadGeometry
from sumo_rl_drive.vehicle.model import VehicleState

N_RAYS = 10
RAY_ANGLES = np.deg2rad(np.arange(-90.0, 91.0, 20.0))  # 10 rays [rad]
RAY_RANGE_M = 200.0
N_CARS = 10
CAR_RANGE_M = 200.0
OBS_SIZE = 4 + N_RAYS + 4 * N_CARS
OBS_CLIP = 5.0

HEADING_SCALE = 0.1  # [rad]
"""Lane keeping lives on heading errors of a few hundredths of a radian (0.02 rad at
100 km/h drifts 0.55 m/s sideways), which /(π/4) made ~0.03: too faint a signal for the
policy to damp its weaving on. Clipped at ±0.5 rad."""
VX_SCALE = 40.0  # [m/s]
VY_SCALE = 5.0  # [m/s]
X_SCALE = 100.0  # [m]
Y_SCALE = 7.0  # [m]
REL_SPEED_SCALE = 20.0  # [m/s]


@dataclass(frozen=True)
class Surroundings:
    """The observed cars in the ego frame, nearest first, plus the leader gap."""

    ids: tuple[str, ...]
    xy: np.ndarray  # (n, 2) centre offsets in the ego frame (x forward, y left) [m]
    rel_speed: np.ndarray  # (n,) their speed minus the ego's [m/s]
    lanes: tuple[int, ...]  # their SUMO lane index
    leader_gap_m: float  # bumper gap to the nearest car ahead in the ego's lane, inf if none


def lateral_sign(geometry: RoadGeometry) -> float:
    """+1 in left-hand traffic, -1 in right-hand: the observation's and the action's
    lateral axis relative to the ego's left (see the module docstring)."""
    return 1.0 if geometry.lefthand else -1.0


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-π, π) [rad]."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def surroundings(
    ego: VehicleState, ego_length: float, ego_lane: int, cars: dict[str, CarState]
) -> Surroundings:
    """The ``N_CARS`` nearest cars within ``CAR_RANGE_M`` of the ego's centre."""
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    rows = []
    half_car = CAR_LENGTH_M / 2
    for vid, car in cars.items():
        cx = car.x - half_car * math.cos(car.heading) - ego.x
        cy = car.y - half_car * math.sin(car.heading) - ego.y
        dist2 = cx * cx + cy * cy
        if dist2 <= CAR_RANGE_M * CAR_RANGE_M:
            rows.append(
                (dist2, vid, c * cx + s * cy, -s * cx + c * cy, car.speed - ego.speed, car.lane)
            )
    rows.sort()
    gap = math.inf  # from every car in range, not only the N_CARS observed
    for _, _, x, _, _, lane in rows:
        if lane == ego_lane and x > 0:
            gap = min(gap, x - (ego_length + CAR_LENGTH_M) / 2)
    rows = rows[:N_CARS]
    n = len(rows)
    xy = np.array([[r[2], r[3]] for r in rows], dtype=float).reshape(n, 2)
    rel = np.array([r[4] for r in rows], dtype=float)
    return Surroundings(tuple(r[1] for r in rows), xy, rel, tuple(r[5] for r in rows), gap)


def build_observation(
    geometry: RoadGeometry, ego: VehicleState, proj: Projection, near: Surroundings
) -> np.ndarray:
    """The scaled observation vector, float32 of shape (OBS_SIZE,)."""
    side = lateral_sign(geometry)
    obs = np.zeros(OBS_SIZE, dtype=np.float32)
    obs[0] = side * wrap_angle(ego.yaw - proj.road_heading) / HEADING_SCALE
    obs[1] = ego.v_x / VX_SCALE
    obs[2] = side * ego.v_y / VY_SCALE
    obs[3] = geometry.lane_offset(proj.d)
    rays = geometry.ray_distances(ego.x, ego.y, ego.yaw, RAY_ANGLES, RAY_RANGE_M, s=proj.s)
    obs[4 : 4 + N_RAYS] = (rays if side > 0 else rays[::-1]) / RAY_RANGE_M
    n = len(near.ids)
    if n:
        cars = np.zeros((n, 4))
        cars[:, 0] = 1.0
        cars[:, 1] = near.xy[:, 0] / X_SCALE
        cars[:, 2] = side * near.xy[:, 1] / Y_SCALE
        cars[:, 3] = near.rel_speed / REL_SPEED_SCALE
        obs[4 + N_RAYS : 4 + N_RAYS + 4 * n] = cars.ravel()
    np.clip(obs, -OBS_CLIP, OBS_CLIP, out=obs)
    return obs
