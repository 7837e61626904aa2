"""The circuits' rule baseline: the centreline at the fastest speed the tyres allow.

``evaluate --policy curve-speed``. A speed profile around the whole course, computed
once per road: ``v(s) ≤ √(lateral · μg / |κ(s)|)`` and the car's top speed, then a
backward pass so that braking at ``braking · μg`` (and at most the car's braking limit)
reaches every curve at its speed, and a forward pass with the traction limit (the
standard forward-backward pass). The driver tracks the profile a little ahead and
follows the centreline with curvature feed-forward plus PD. With ``line_p`` it drives
the racing line (:mod:`~sumo_rl_drive.policies.racing_line`) within ``|p| <= line_p``
instead, the profile computed on that line's curvature and length
(``evaluate --policy racing-line``: :data:`RACING_LINE_P`). With no ``friction_mu``
(the highway's cars) it assumes μ = 1.

With ``preview_m`` it drives as a driver who sees only that far ahead may: never faster
than it can brake from to the tightest curve a course may have (:data:`MIN_RADIUS_M`)
within ``preview_m``. That is the teacher of ``distil --teacher curve-speed``: the
policy's edge rays reach 200 m, and a speed it cannot see the end of cannot be learned.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.policies.keep_lane import lateral_speed
from sumo_rl_drive.policies.racing_line import racing_line
from sumo_rl_drive.sim.course import MIN_RADIUS_M
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.vehicle.model import G, VehicleParams

RACING_LINE_P = 0.5
"""``evaluate --policy racing-line``'s track: the circuit reward's band (|p| <= 0.5),
3 m from the edges of a 12 m track."""


def speed_profile(
    s: np.ndarray,
    curvature: np.ndarray,
    length: float,
    params: VehicleParams,
    lateral: float = 0.9,
    braking: float = 0.6,
    preview_m: float | None = None,
    step: np.ndarray | None = None,
    combined: bool = False,
) -> np.ndarray:
    """The fastest speed [m/s] at each of the ring positions ``s`` (evenly spaced round a
    closed course of ``length``) for the curvature there: the share ``lateral`` of the
    grip for cornering, ``braking`` of it (and the car's limits) for braking ahead; with
    ``preview_m``, capped at the speed that brakes to the tightest curve within it.
    ``step``: the path's length from each point to the next, where the path driven is not
    the one ``s`` measures (a racing line); default ``length / len(s)`` each. ``combined``:
    braking and accelerating also share the grip with the cornering there (the friction
    circle, with the corners' margin: ``√((lateral·μg)² − (v²κ)²)`` at most), for a line
    whose corners begin gradually, where a car brakes and turns at once."""
    grip = (params.friction_mu or 1.0) * G
    decel = min(braking * grip, params.max_decel)
    top = params.max_speed
    if preview_m is not None:
        # the tightest curve a course may have, or the path's own if tighter (a racing
        # line's hairpin apex)
        tightest = min(MIN_RADIUS_M, 1 / max(float(np.abs(curvature).max()), 1e-9))
        top = min(top, math.sqrt(lateral * grip * tightest + 2 * decel * preview_m))
    v = np.minimum(np.sqrt(lateral * grip / np.maximum(np.abs(curvature), 1e-9)), top)
    ds = np.full(len(s), length / len(s)) if step is None else np.asarray(step, dtype=float)
    accel = min(braking * grip, params.max_accel)
    k = np.abs(curvature)
    budget = lateral * grip  # combined: the share of the grip the plan may use in all

    def left(limit: float, i: int, speed: float) -> float:
        """``limit``, or less where the corner at ``i`` takes the grip at ``speed``."""
        if not combined:
            return limit
        return min(limit, math.sqrt(max(budget**2 - (speed * speed * k[i]) ** 2, 0.0)))

    for _ in range(2):  # twice round: the passes wrap across the start line
        for i in range(len(v) - 1, -1, -1):  # backward: brake in time for what follows
            after = v[(i + 1) % len(v)]
            grip_left = left(decel, (i + 1) % len(v), after)  # the corner where it is `after`
            v[i] = min(v[i], math.sqrt(after**2 + 2 * grip_left * ds[i]))
    for _ in range(2):
        for i in range(len(v)):  # forward: no faster than the car can accelerate
            before = v[i - 1]
            v[i] = min(v[i], math.sqrt(before**2 + 2 * left(accel, i - 1, before) * ds[i - 1]))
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
        line_p: float | None = None,  # the racing line within |p| <= this; None: centreline
    ) -> None:
        self.preview_s, self.kv, self.kp, self.kd = preview_s, kv, kp, kd
        self.lateral, self.braking, self.preview_m = lateral, braking, preview_m
        self.line_p = line_p
        # by road and car: courses in turn (the dict holds the road, so its id stays its own)
        self._roads: dict[tuple[int, VehicleParams], tuple[RoadGeometry, _Tables]] = {}

    def act(self, env: HighwayCruiseEnv) -> np.ndarray:
        """The action in [-1, 1]² for :meth:`accelerations`."""
        return np.clip(env.action_for(*self.accelerations(env)), -1.0, 1.0).astype(np.float32)

    def accelerations(self, env: HighwayCruiseEnv) -> tuple[float, float]:
        """Desired (a_x, a_y) in the ego's local frame [m/s²]."""
        g, st = env.geometry, env.ego.state
        t = self._tables(g, env.params)
        proj = g.project(st.x, st.y)
        v = st.speed
        target = float(np.interp(proj.s + v * self.preview_s, t.s, t.v, period=g.length))
        ahead = proj.s + v * 0.1
        k = float(np.interp(ahead, t.s, t.k, period=g.length))
        if t.line is None:  # the centreline: PD on the offset, the speed by the gain alone
            a_y = v * v * k - self.kp * proj.d - self.kd * lateral_speed(st, proj.road_heading)
            return self.kv * (target - v), a_y
        d, slope, accel = (float(np.interp(ahead, t.s, a, period=g.length)) for a in t.line)
        # the line's own lateral speed, taking ds/dt = v (a few % off where the car is at
        # an angle or far off the centreline in a tight corner; the PD takes up the rest)
        d_speed = lateral_speed(st, proj.road_heading) - v * slope
        a_y = v * v * k - self.kp * (proj.d - d) - self.kd * d_speed
        # the profile's own acceleration plus the gain on the speed error; steering first:
        # braking gets only the grip the corner leaves
        grip = (env.params.friction_mu or 1.0) * G
        a_x = max(accel + self.kv * (target - v), -math.sqrt(max(grip * grip - a_y * a_y, 0.0)))
        return a_x, a_y

    def profile(self, env: HighwayCruiseEnv) -> tuple[np.ndarray, np.ndarray]:
        """``(s, v)``: the course's speed profile [m, m/s]."""
        t = self._tables(env.geometry, env.params)
        return t.s, t.v

    def _tables(self, g: RoadGeometry, params: VehicleParams) -> _Tables:
        key = (id(g), params)
        if key not in self._roads:
            grip = (self.lateral, self.braking, self.preview_m)
            if self.line_p is None:
                s, k = g.curvature_table(spacing=1.0)
                v = speed_profile(s, k, g.length, params, *grip)
                line_tables = None
            else:
                line = racing_line(g, self.line_p * g.half_width)
                s, k, d = line.s, line.curvature, line.offset
                slope = (np.roll(d, -1) - np.roll(d, 1)) / (2 * g.length / len(s))
                v = speed_profile(s, k, g.length, params, *grip, line.step, combined=True)
                accel = (np.roll(v, -1) ** 2 - v**2) / (2 * line.step)
                line_tables = (d, slope, accel)
            self._roads[key] = (g, _Tables(s, k, v, line_tables))
        return self._roads[key][1]


class _Tables(NamedTuple):
    """The driven path on a grid of the centreline's ``s`` [m]: its curvature [1/m] and the
    speed profile [m/s]; on a racing line also its offset from the centreline [m], that
    offset's slope d'(s) and the profile's acceleration [m/s²] (None on the centreline)."""

    s: np.ndarray
    k: np.ndarray
    v: np.ndarray
    line: tuple[np.ndarray, np.ndarray, np.ndarray] | None
