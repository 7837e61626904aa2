"""The circuits' rule baseline: the centreline at the fastest speed the tyres allow.

``evaluate --policy curve-speed``. A speed profile around the whole course, computed
once per road: ``v(s) ≤ √(lateral · μg / |κ(s)|)`` and the car's top speed, then a
backward pass so that braking at ``braking · μg`` (and at most the car's braking limit)
reaches every curve at its speed, and a forward pass with the traction limit (the
standard forward-backward pass). The driver tracks the profile a little ahead and
follows the centreline with curvature feed-forward plus PD. With no ``friction_mu``
(the highway's cars) it assumes μ = 1.

With ``preview_m`` it drives as a driver who sees only that far ahead may: never faster
than it can brake from to the tightest curve a course may have (:data:`MIN_RADIUS_M`)
within ``preview_m``. That is the teacher of ``distil --teacher curve-speed``: the
policy's edge rays reach 200 m, and a speed it cannot see the end of cannot be learned.
"""

from __future__ import annotations

import math

import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.policies.keep_lane import lateral_speed
from sumo_rl_drive.sim.course import MIN_RADIUS_M
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.vehicle.model import G, VehicleParams


def speed_profile(
    s: np.ndarray,
    curvature: np.ndarray,
    length: float,
    params: VehicleParams,
    lateral: float = 0.9,
    braking: float = 0.6,
    preview_m: float | None = None,
) -> np.ndarray:
    """The fastest speed [m/s] at each of the ring positions ``s`` (evenly spaced round a
    closed course of ``length``) for the curvature there: the share ``lateral`` of the
    grip for cornering, ``braking`` of it (and the car's limits) for braking ahead; with
    ``preview_m``, capped at the speed that brakes to the tightest curve within it."""
    grip = (params.friction_mu or 1.0) * G
    decel = min(braking * grip, params.max_decel)
    top = params.max_speed
    if preview_m is not None:
        top = min(top, math.sqrt(lateral * grip * MIN_RADIUS_M + 2 * decel * preview_m))
    v = np.minimum(np.sqrt(lateral * grip / np.maximum(np.abs(curvature), 1e-9)), top)
    ds = length / len(s)
    accel = min(braking * grip, params.max_accel)
    for _ in range(2):  # twice round: the passes wrap across the start line
        for i in range(len(v) - 1, -1, -1):  # backward: brake in time for what follows
            v[i] = min(v[i], math.sqrt(v[(i + 1) % len(v)] ** 2 + 2 * decel * ds))
    for _ in range(2):
        for i in range(len(v)):  # forward: no faster than the car can accelerate
            v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * accel * ds))
    return v


class CurveSpeedDriver:
    """Centreline, speed profile (module docstring)."""

    def __init__(
        self,
        preview_s: float = 0.3,  # the profile is read this far ahead [s]
        kv: float = 2.0,  # speed gain [1/s]
        kp: float = 0.6,  # lateral offset gain [1/s²]
        kd: float = 1.6,  # lateral speed gain [1/s]
        lateral: float = 0.9,  # share of the grip used in corners
        braking: float = 0.6,  # share of the grip braking ahead for a curve
        preview_m: float | None = None,  # how far ahead the driver sees (module docstring)
    ) -> None:
        self.preview_s, self.kv, self.kp, self.kd = preview_s, kv, kp, kd
        self.lateral, self.braking, self.preview_m = lateral, braking, preview_m
        self._road: tuple[RoadGeometry, np.ndarray, np.ndarray, np.ndarray] | None = None

    def act(self, env: HighwayCruiseEnv) -> np.ndarray:
        """The action in [-1, 1]² for :meth:`accelerations`."""
        return np.clip(env.action_for(*self.accelerations(env)), -1.0, 1.0).astype(np.float32)

    def accelerations(self, env: HighwayCruiseEnv) -> tuple[float, float]:
        """Desired (a_x, a_y) in the ego's local frame [m/s²]."""
        g, st = env.geometry, env.ego.state
        s_table, k_table, v_table = self._tables(g, env.params)
        proj = g.project(st.x, st.y)
        v = st.speed
        target = float(np.interp(proj.s + v * self.preview_s, s_table, v_table, period=g.length))
        k = float(np.interp(proj.s + v * 0.1, s_table, k_table, period=g.length))
        a_y = v * v * k - self.kp * proj.d - self.kd * lateral_speed(st, proj.road_heading)
        return self.kv * (target - v), a_y

    def profile(self, env: HighwayCruiseEnv) -> tuple[np.ndarray, np.ndarray]:
        """``(s, v)``: the course's speed profile [m, m/s]."""
        s_table, _, v_table = self._tables(env.geometry, env.params)
        return s_table, v_table

    def _tables(
        self, g: RoadGeometry, params: VehicleParams
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._road is None or self._road[0] is not g:
            s, k = g.curvature_table(spacing=1.0)
            v = speed_profile(s, k, g.length, params, self.lateral, self.braking, self.preview_m)
            self._road = (g, s, k, v)
        return self._road[1], self._road[2], self._road[3]
