"""Top-down ``rgb_array`` frames: the road around the ego, the ego and the other cars.

The view is centred on the ego and turned so that the ego drives to the right.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from sumo_rl_drive.sim.bridge import CarState
from sumo_rl_drive.sim.cars import CAR_LENGTH_M, CAR_WIDTH_M, centre_of
from sumo_rl_drive.sim.footprint import corners
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.units import KMH_PER_MS
from sumo_rl_drive.vehicle.model import VehicleParams, VehicleState

WIDTH_PX, HEIGHT_PX = 640, 200
PX_PER_M = 4.0  # 160 m × 50 m of road
GRASS = (86, 125, 70)
ASPHALT = (70, 70, 74)
MARKING = (235, 235, 235)
EGO_COLOUR = (220, 40, 40)
CAR_COLOURS = ((110, 140, 230), (240, 170, 60))  # traveling, passing lane


def draw_frame(
    geometry: RoadGeometry,
    ego: VehicleState,
    params: VehicleParams,
    cars: dict[str, CarState],
) -> np.ndarray:
    """One frame, uint8 of shape (HEIGHT_PX, WIDTH_PX, 3)."""
    img = Image.new("RGB", (WIDTH_PX, HEIGHT_PX), GRASS)
    draw = ImageDraw.Draw(img)
    c, s = math.cos(-ego.yaw), math.sin(-ego.yaw)

    def px(points: np.ndarray | list[tuple[float, float]]) -> list[tuple[float, float]]:
        pts = np.asarray(points, dtype=float) - (ego.x, ego.y)
        x = pts[:, 0] * c - pts[:, 1] * s
        y = pts[:, 0] * s + pts[:, 1] * c
        return list(zip(WIDTH_PX / 2 + x * PX_PER_M, HEIGHT_PX / 2 - y * PX_PER_M, strict=False))

    s_ego = geometry.project(ego.x, ego.y).s
    n = 120
    ss = s_ego + np.linspace(-110.0, 110.0, n)
    hw = geometry.half_width
    left = [geometry.point_at(v, +hw)[:2] for v in ss]
    right = [geometry.point_at(v, -hw)[:2] for v in ss]
    draw.polygon(px(left + right[::-1]), fill=ASPHALT)
    for edge in (left, right):
        draw.line(px(edge), fill=MARKING, width=2)
    mid = px([geometry.point_at(v, 0.0)[:2] for v in ss])
    for k in range(0, n - 1, 4):  # dashed lane divider
        draw.line(mid[k : k + 2], fill=MARKING, width=1)
    for car in cars.values():
        cx, cy = centre_of(car.x, car.y, car.heading)
        colour = CAR_COLOURS[min(max(car.lane, 0), 1)]
        draw.polygon(px(corners(cx, cy, car.heading, CAR_LENGTH_M, CAR_WIDTH_M)), fill=colour)
    draw.polygon(px(corners(ego.x, ego.y, ego.yaw, params.length, params.width)), fill=EGO_COLOUR)
    draw.text((6, 4), f"{ego.speed * KMH_PER_MS:5.1f} km/h", fill=MARKING)
    return np.asarray(img, dtype=np.uint8)
