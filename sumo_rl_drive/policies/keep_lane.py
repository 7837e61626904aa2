"""A hand-written driver: lane keeping plus IDM car following, in the env's action space.

It is the ``keep-lane`` baseline (traveling lane, desired 110 km/h, never overtakes) and
a test tool that drives the ego for long runs without an RL policy.
"""

from __future__ import annotations

import math

import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import LANE_FRAMES
from sumo_rl_drive.units import MS_PER_KMH
from sumo_rl_drive.vehicle.model import VehicleState


def lateral_speed(state: VehicleState, road_heading: float) -> float:
    """How fast the CG moves across the road [m/s], + to the left. Along the CG velocity,
    ``yaw + beta``: on a curve the heading turns ``beta`` away from the path, and a
    damping term that read the heading alone pushed the car off its lane centre."""
    return state.speed * math.sin(state.yaw + state.beta - road_heading)


class LaneKeepingDriver:
    """Follows a lane's centre (curvature feedforward + PD on the offset) with IDM speed."""

    def __init__(
        self,
        lane: int = 0,
        desired_speed_kmh: float = 110.0,
        headway_s: float = 1.5,  # IDM desired time gap T [s]
        min_gap_m: float = 2.0,  # IDM jam distance s0 [m]
        max_accel: float = 1.5,  # IDM a [m/s²]
        comfort_decel: float = 2.0,  # IDM b [m/s²]
        accel_exponent: float = 4.0,  # IDM δ: how sharply the free-road pull ends at v0
        follow_gap_m: float = 0.0,  # IDM's desired gap s* is at least this [m]
        kp: float = 0.6,  # lateral offset gain [1/s²]
        kd: float = 1.6,  # lateral speed gain [1/s]
    ) -> None:
        self.lane = lane
        self.v0 = desired_speed_kmh * MS_PER_KMH
        self.T, self.s0, self.a, self.b = headway_s, min_gap_m, max_accel, comfort_decel
        self.delta = accel_exponent
        self.follow_gap = follow_gap_m
        self.kp, self.kd = kp, kd

    def accelerations(self, env: HighwayCruiseEnv) -> tuple[float, float]:
        """Desired (a_x, a_y) in the ego's local frame [m/s²]."""
        g, st = env.geometry, env.ego.state
        proj = g.project(st.x, st.y)
        err = proj.d - g.lane_centre_d(self.lane)  # + left of the lane centre [m]
        v = st.speed
        d_dot = lateral_speed(st, proj.road_heading)
        a_y = v * v * g.curvature(proj.s + v * 0.3) - self.kp * err - self.kd * d_dot
        a_x = self.a * (1 - (v / self.v0) ** self.delta)
        near = env.surroundings
        if near is not None:
            for (x, _), rel, lane in zip(near.xy, near.rel_speed, near.lanes, strict=False):
                if lane == self.lane and x > 0:  # nearest car ahead in our lane
                    gap = max(x - (env.params.length + 5.0) / 2, 0.1)
                    dv = -rel  # closing speed [m/s]
                    s_star = self.s0 + max(
                        0.0, v * self.T + v * dv / (2 * math.sqrt(self.a * self.b))
                    )
                    s_star = max(s_star, self.follow_gap)
                    a_x -= self.a * (s_star / gap) ** 2
                    break
        return a_x, a_y

    def act(self, env: HighwayCruiseEnv) -> np.ndarray:
        """The action in [-1, 1]² that asks the env for :meth:`accelerations`."""
        return action_toward_lane(env, *self.accelerations(env), self.lane)


def action_toward_lane(env: HighwayCruiseEnv, a_x: float, a_y: float, lane: int) -> np.ndarray:
    """The action in [-1, 1]² for ``(a_x, a_y)`` [m/s², ego frame], a rule driver's wish
    that steers to ``lane``'s centre: in the env's lane frame the lateral action names
    that centre (the env's lane controller steers), in the others it asks for ``a_y``."""
    u_x, u_y = env.action_for(a_x, a_y)
    if env.action_frame in LANE_FRAMES:
        u_y = env.lane_action(env.geometry.lane_centre_d(lane))
    return np.clip([u_x, u_y], -1.0, 1.0).astype(np.float32)
