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
[54:]       n      optional: the road's curvature over n windows   sign·sqrt(|κ|·15 m)
                   ahead (agent file ``curvature_preview_m``,
                   :mod:`sumo_rl_drive.env.preview`)
[54+n:]     12     optional (agent file ``lane_neighbours``): per      1/0, / 100 m,
                   lane (traveling, passing) the nearest observed      / 20 m/s
                   car ahead and behind: presence, bumper gap,
                   relative speed; none: 0, 2 (200 m), 0
==========  =====  ==============================================  ===================

The lane block holds nothing the car slots do not: it sorts them by lane, which a
network otherwise has to learn (the ten slots are ordered by distance, both lanes mixed).

The lateral axis is the driving side's: in right-hand traffic every lateral quantity
(heading error, v_y, car y, the ray order) is mirrored, so that the passing lane lies to
the right as in the paper's left-hand traffic and one policy drives on both sides (the
env mirrors the lateral action to match). In left-hand traffic nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from sumo_rl_drive.sim.bridge import CarState
from sumo_rl_drive.sim.cars import CAR_LENGTH_M
from sumo_rl_drive.sim.road import Projection, RoadGeometry
from sumo_rl_drive.vehicle.model import VehicleState

N_RAYS = 10
RAY_ANGLES = np.deg2rad(np.arange(-90.0, 91.0, 20.0))  # 10 rays [rad]
RAY_RANGE_M = 200.0


def ray_fan(angles_deg: Sequence[float] | None) -> np.ndarray:
    """The edge rays [rad] of a fan given in degrees (None: :data:`RAY_ANGLES`, the
    paper's); ValueError unless ``N_RAYS`` angles ascend strictly within ±90° and are
    symmetric about 0 (so the mirrored order is the other side's fan)."""
    if angles_deg is None:
        return RAY_ANGLES
    v = [float(a) for a in angles_deg]
    if len(v) != N_RAYS:
        raise ValueError(f"must list {N_RAYS} angles (got {len(v)})")
    if any(not -90 <= a <= 90 for a in v) or any(
        a >= b for a, b in zip(v[:-1], v[1:], strict=True)
    ):
        raise ValueError(f"must ascend strictly within [-90, 90] deg (got {v})")
    if any(abs(a + b) > 1e-9 for a, b in zip(v, v[::-1], strict=True)):
        raise ValueError(f"must be symmetric about 0 (got {v})")
    return np.deg2rad(np.asarray(v))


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


class Surroundings(NamedTuple):
    """The observed cars in the ego frame, nearest first, plus the leader gap (an
    immutable named tuple: built every step)."""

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


_PI, _TWO_PI = math.pi, 2 * math.pi  # wrap_angle's constants, for the inlined copies
_HALF_CAR = CAR_LENGTH_M / 2  # centre_of's shift, for its inlined copy


NearCars = tuple[
    tuple[str, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[int, ...], float
]
"""``(ids, x, y, rel_speed, lanes, leader_gap_m)``: :class:`Surroundings` as plain values."""


def nearest_cars(
    ego: VehicleState, ego_length: float, ego_lane: int, cars: dict[str, CarState]
) -> NearCars:
    """:func:`surroundings` as plain tuples of floats (what the env steps with)."""
    cos, sin = math.cos, math.sin
    c, s = cos(ego.yaw), sin(ego.yaw)
    ex, ey, speed = ego.x, ego.y, ego.speed
    reach2 = CAR_RANGE_M * CAR_RANGE_M
    half_lengths = (ego_length + CAR_LENGTH_M) / 2
    rows: list[tuple[float, str, float, float, float, int]] = []
    append = rows.append
    gap = math.inf  # from every car in range, not only the N_CARS observed
    for vid, (fx, fy, heading, car_speed, lane) in cars.items():
        cx = fx - _HALF_CAR * cos(heading) - ex  # centre_of(...) from the ego's centre
        cy = fy - _HALF_CAR * sin(heading) - ey
        dist2 = cx * cx + cy * cy
        if dist2 <= reach2:
            x = c * cx + s * cy
            if lane == ego_lane and x > 0 and x - half_lengths < gap:
                gap = x - half_lengths  # min(gap, x - half_lengths)
            append((dist2, vid, x, -s * cx + c * cy, car_speed - speed, lane))
    if not rows:
        return (), (), (), (), (), gap
    rows.sort()
    _, ids, xs, ys, rel, lanes = zip(*rows[:N_CARS], strict=True)
    return ids, xs, ys, rel, lanes, gap


def surroundings_of(near: NearCars) -> Surroundings:
    """The :class:`Surroundings` of :func:`nearest_cars`'s values."""
    ids, xs, ys, rel, lanes, gap = near
    if not ids:
        return Surroundings((), np.zeros((0, 2)), np.zeros(0), (), gap)
    values = np.array((xs, ys, rel))  # one array; xy is a (transposed) view of it
    # Surroundings(...) without its __new__ call (this runs every step)
    return tuple.__new__(Surroundings, (ids, values[:2].T, values[2], lanes, gap))


def surroundings(
    ego: VehicleState, ego_length: float, ego_lane: int, cars: dict[str, CarState]
) -> Surroundings:
    """The ``N_CARS`` nearest cars within ``CAR_RANGE_M`` of the ego's centre."""
    return surroundings_of(nearest_cars(ego, ego_length, ego_lane, cars))


def build_observation(
    geometry: RoadGeometry, ego: VehicleState, proj: Projection, near: Surroundings
) -> np.ndarray:
    """The scaled observation vector, float32 of shape (OBS_SIZE,)."""
    xs, ys = near.xy.T.tolist()
    return observation_vector(geometry, ego, proj, xs, ys, near.rel_speed.tolist())


def observation_vector(
    geometry: RoadGeometry,
    ego: VehicleState,
    proj: Projection,
    xs: Sequence[float],
    ys: Sequence[float],
    rel_speed: Sequence[float],
    velocity: tuple[float, float] | None = None,
    ray_angles: np.ndarray | Sequence[float] = RAY_ANGLES,
    tail: Sequence[float] = (),
) -> np.ndarray:
    """:func:`build_observation` from the observed cars' values as plain floats
    (``velocity``: ``ego.velocity`` if the caller has it already; ``ray_angles``: the edge
    rays [rad], ascending and symmetric about 0; ``tail``: the optional items appended
    after the ``OBS_SIZE`` ones, the curvature preview's and the lane block's)."""
    side = 1.0 if geometry.lefthand else -1.0  # lateral_sign(geometry)
    v_x, v_y = ego.velocity if velocity is None else velocity
    rays = geometry.ray_distance_list(ego.x, ego.y, ego.yaw, ray_angles, RAY_RANGE_M, s=proj.s)
    heading_error = (ego.yaw - proj.road_heading + _PI) % _TWO_PI - _PI  # wrap_angle
    # clipped to ±OBS_CLIP here, in float64, as np.clip would clip the float32 values
    # (rounding to float32 keeps the order, and ±OBS_CLIP is exact), where a value can
    # reach it: rays lie in [0, 1], |x| / X_SCALE <= 2 (cars within 200 m)
    hi, lo = OBS_CLIP, -OBS_CLIP
    head = side * heading_error / HEADING_SCALE
    v_x = v_x / VX_SCALE
    v_y = side * v_y / VY_SCALE
    p = geometry.lane_offset(proj.d)
    values = [
        hi if head > hi else (lo if head < lo else head),
        hi if v_x > hi else (lo if v_x < lo else v_x),
        hi if v_y > hi else (lo if v_y < lo else v_y),
        hi if p > hi else (lo if p < lo else p),
    ]
    values += [r / RAY_RANGE_M for r in (rays if side > 0 else rays[::-1])]
    values += car_items(xs, ys, rel_speed, side)
    values += _ZEROS[len(values) :]
    values += tail
    return np.array(values, dtype=np.float32)  # float64 -> float32, as numpy rounds


_ZEROS = [0.0] * OBS_SIZE


def car_items(
    xs: Sequence[float], ys: Sequence[float], rel_speed: Sequence[float], side: float
) -> list[float]:
    """The car slots' items of the observed cars, nearest first (4 per car, the empty slots
    not included); ``side``: :func:`lateral_sign`."""
    hi, lo = OBS_CLIP, -OBS_CLIP
    values: list[float] = []
    for x, y, dv in zip(xs, ys, rel_speed, strict=True):
        y = side * y / Y_SCALE
        dv = dv / REL_SPEED_SCALE
        values += (
            1.0,
            x / X_SCALE,
            hi if y > hi else (lo if y < lo else y),
            hi if dv > hi else (lo if dv < lo else dv),
        )
    return values


LANE_NEIGHBOUR_ITEMS = 12  # 2 lanes x (ahead, behind) x (presence, gap, relative speed)
_NO_NEIGHBOUR = (0.0, CAR_RANGE_M / X_SCALE, 0.0)


def lane_neighbours(
    xs: Sequence[float], rel_speed: Sequence[float], lanes: Sequence[int], half_lengths: float
) -> list[float]:
    """The lane block (module docstring) of the observed cars: for lane 0 (traveling) then
    1 (passing), the nearest car ahead (centre in front of the ego's) then behind, each as
    presence, bumper gap / ``X_SCALE`` (negative alongside) and relative speed /
    ``REL_SPEED_SCALE``, clipped to ±``OBS_CLIP``; ``half_lengths``: the ego's and a car's
    half lengths [m]."""
    nearest: dict[tuple[int, bool], tuple[float, float]] = {}
    for x, dv, lane in zip(xs, rel_speed, lanes, strict=True):
        key = (lane, x > 0)
        if key not in nearest or abs(x) < abs(nearest[key][0]):
            nearest[key] = (x, dv)
    out: list[float] = []
    for lane in (0, 1):
        for ahead in (True, False):
            if (lane, ahead) not in nearest:
                out += _NO_NEIGHBOUR
                continue
            x, dv = nearest[lane, ahead]
            gap = (abs(x) - half_lengths) / X_SCALE
            out += (1.0, max(-OBS_CLIP, gap), min(OBS_CLIP, max(-OBS_CLIP, dv / REL_SPEED_SCALE)))
    return out


def with_cars(
    obs: np.ndarray,
    near: Surroundings,
    lefthand: bool,
    lane_block: bool,
    half_lengths: float,
) -> np.ndarray:
    """``obs`` with other cars: its car slots (and, if ``lane_block``, its lane block, the
    last items) rebuilt from ``near`` as :func:`observation_vector` and
    :func:`lane_neighbours` build them; the cars farther than ``CAR_RANGE_M`` dropped, the
    ``N_CARS`` nearest kept, nearest first. Everything else (the ego, the rays, the
    curvature preview) is ``obs``'s; ``half_lengths``: the ego's and a car's half lengths [m]."""
    dist = np.hypot(near.xy[:, 0], near.xy[:, 1])
    order = [i for i in np.argsort(dist, kind="stable") if dist[i] <= CAR_RANGE_M][:N_CARS]
    xs = [float(near.xy[i, 0]) for i in order]
    ys = [float(near.xy[i, 1]) for i in order]
    rel = [float(near.rel_speed[i]) for i in order]
    items = car_items(xs, ys, rel, 1.0 if lefthand else -1.0)
    out = np.array(obs, dtype=np.float32, copy=True)
    out[OBS_SIZE - 4 * N_CARS : OBS_SIZE] = items + [0.0] * (4 * N_CARS - len(items))
    if lane_block:
        lanes = [near.lanes[i] for i in order]
        out[-LANE_NEIGHBOUR_ITEMS:] = lane_neighbours(xs, rel, lanes, half_lengths)
    return out


_LATERAL = [0, 2, 3, *range(16, OBS_SIZE, 4)]  # heading error, v_y, p, every car's y
_RAYS = slice(4, 4 + N_RAYS)


def mirror_observation(obs: np.ndarray, lane_neighbours: bool = False) -> np.ndarray:
    """The observation of the state's mirror image (the road and the car reflected left to
    right), for observations of shape (..., OBS_SIZE + a preview's size [+ the lane
    block's, if ``lane_neighbours``]): the lateral items and the curvature preview
    negated, the rays' order reversed (every fan is symmetric about 0, :func:`ray_fan`),
    the lane block's two lanes swapped. Its own inverse.
    A valid state of the same road only where left and right are alike (a circuit, no
    traffic): on the highway it swaps the traveling and the passing lane."""
    out = np.array(obs, copy=True)
    out[..., _LATERAL] = -out[..., _LATERAL]
    out[..., _RAYS] = out[..., _RAYS][..., ::-1]
    end = obs.shape[-1] - (LANE_NEIGHBOUR_ITEMS if lane_neighbours else 0)
    out[..., OBS_SIZE:end] = -out[..., OBS_SIZE:end]  # the preview's curvatures
    if lane_neighbours:
        half = LANE_NEIGHBOUR_ITEMS // 2
        out[..., end : end + half] = obs[..., end + half :]
        out[..., end + half :] = obs[..., end : end + half]
    return out
