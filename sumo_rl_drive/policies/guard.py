"""A cut-in guard: a rule that vetoes lane changes in front of faster cars.

Not part of any policy. ``evaluate --guard`` puts it between a policy and the env: while
the ego moves toward the other lane and a car there is alongside, would reach the ego
from behind within ``gate_s``, or would be reached ahead within ``gate_s``, the lateral
action is replaced by lane keeping in the ego's own lane, and the longitudinal one by
the lower of the policy's and car following (IDM) behind the ego's leader. Once the
ego's centre has crossed into the other lane it no longer intervenes. The evaluation
reports the policy as ``NAME+guard`` and counts the steps it overrode.

:class:`GuardedTraining` puts the same guard into a training env (agent field
``training_guard_penalty``): the learner never crashes by cutting in, and each step the
guard overrides costs it in proportion to how far the guard had to correct its action,
so the policy gradient points from the attempted action toward the guard's.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.policies.keep_lane import LaneKeepingDriver, lateral_speed
from sumo_rl_drive.sim.cars import CAR_LENGTH_M


class CutInGuard:
    """Holds the ego in its lane while a lane change would cut in front of a faster car."""

    def __init__(
        self,
        gate_s: float = 3.0,  # a car behind closer than this in time blocks the change [s]
        alongside_m: float = 7.0,  # |x| below this (centres) counts as alongside [m]
        # a lane change has started once the ego moves toward the other lane this fast [m/s]
        moving_mps: float = 0.2,
        drift_m: float = 0.3,  # ... or is this far off its lane centre toward it [m]
        # also block an action that would accelerate the ego toward it this hard [m/s²]
        # (None: judge by the ego's motion only, as evaluate --guard does)
        anticipate_mps2: float | None = None,
    ) -> None:
        self.gate_s, self.alongside_m = gate_s, alongside_m
        self.moving_mps, self.drift_m = moving_mps, drift_m
        self.anticipate_mps2 = anticipate_mps2
        self.keep = (LaneKeepingDriver(lane=0), LaneKeepingDriver(lane=1))
        self.overrides = 0  # steps whose lateral action was replaced

    def blocked_lane(self, env: HighwayCruiseEnv, action: np.ndarray | None = None) -> int | None:
        """The ego's lane if it is moving toward the other lane in front of a car there
        (or, with ``anticipate_mps2``, ``action`` would start such a move)."""
        g, st, near = env.geometry, env.ego.state, env.surroundings
        if near is None:
            return None
        proj = g.project(st.x, st.y)
        lane = 0 if g.lane_offset(proj.d) < 0 else 1
        here = g.lane_centre_d(lane)
        toward = math.copysign(1.0, g.lane_centre_d(1 - lane) - here)
        d_dot = lateral_speed(st, proj.road_heading)
        moving = toward * d_dot >= self.moving_mps or toward * (proj.d - here) >= self.drift_m
        if not moving and not (action is not None and self._pushes(env, action, toward, proj.s)):
            return None
        for (x, _), dv, car_lane in zip(near.xy, near.rel_speed, near.lanes, strict=False):
            if car_lane == lane:
                continue
            gap = abs(x) - (env.params.length + CAR_LENGTH_M) / 2  # bumper to bumper [m]
            closing = dv > 0 if x < 0 else dv < 0  # from behind, or a slower car ahead
            if abs(x) < self.alongside_m or (closing and gap < self.gate_s * abs(dv)):
                return lane
        return None

    def _pushes(self, env: HighwayCruiseEnv, action: np.ndarray, toward: float, s: float) -> bool:
        """Whether ``action`` accelerates the ego toward the other lane (``anticipate_mps2``)."""
        if self.anticipate_mps2 is None:
            return False
        v = env.ego.state.speed
        a_d = env.lateral_accel_of(action) - v * v * env.geometry.curvature(s)  # off the road
        return toward * a_d >= self.anticipate_mps2

    def filter(self, action: np.ndarray, env: HighwayCruiseEnv) -> np.ndarray:
        """``action``, or lane keeping and at most IDM's acceleration if blocked."""
        lane = self.blocked_lane(env, action)
        if lane is None:
            return action
        self.overrides += 1
        keep = self.keep[lane].act(env)
        return np.array([min(float(action[0]), keep[0]), keep[1]], np.float32)


class GuardedTraining(gymnasium.Wrapper[Any, Any, Any, Any]):
    """A highway env behind a :class:`CutInGuard` that charges for its corrections.

    The policy's action goes through the guard. A step the guard overrode earns the env's
    reward minus ``penalty`` times the L1 distance between the policy's action and the
    guard's (action units); ``info["guard_override"]`` says whether it did. A constant
    charge per overridden step would not do: every attempt that starts a lane change is
    overridden alike, so it would not say which action is better.
    """

    def __init__(self, env: HighwayCruiseEnv, penalty: float, guard: CutInGuard | None = None):
        super().__init__(env)
        self.highway, self.penalty = env, penalty
        self.guard = guard or CutInGuard()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        before = self.guard.overrides
        attempted = np.asarray(action, dtype=np.float32)
        safe = self.guard.filter(attempted, self.highway)
        obs, reward, terminated, truncated, info = self.env.step(safe)
        info["guard_override"] = self.guard.overrides > before
        correction = float(np.abs(safe - attempted).sum())
        return obs, float(reward) - self.penalty * correction, terminated, truncated, info
