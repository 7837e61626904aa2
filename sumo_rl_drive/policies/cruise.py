"""A hand-written highway driver that overtakes: the ``cruise`` baseline and teacher.

:class:`LaneKeepingDriver` (lane centre PD + IDM at 110 km/h, δ = 16 [5], a gap of at least
30 m [6]) plus two rules, both read from what the policy observes (the ten nearest cars,
the road ahead), never tuned to one scenario's geometry or traffic:

- **Curve speed.** No faster than ``√(curve_accel / |κ|)`` on any curve within reach,
  braking toward it at ``curve_decel`` at most (the road's curvature table ahead).
- **Lane choice.** From the traveling lane it moves over when its leader is slower than
  it wants to drive and the passing lane is free enough; from the passing lane it moves
  back as soon as the traveling lane ahead lets it keep its speed, with a margin between
  the two judgements so that it does not go back and forth [4]. A move needs a gap:
  no car alongside, a car behind in the target lane that would not have to brake harder
  than ``rear_decel`` to stay behind, and room ahead of it; a move out into the passing
  lane needs less room (``pass_gap_m``, ``pass_headway_s``) than one back [2]. A move
  whose gaps shrink below ``abort_share`` of that before the ego's centre crosses the
  lane line is called off.

It is the ``cruise`` policy of ``evaluate`` and ``results run``, and the teacher that
``distil --teacher cruise`` copies into a network.

[1] highway-paper's speed and lateral-acceleration terms trade off best near 6 m/s² on a
    120 m curve (0.88 against 0.85 at 5.5); 5.8 leaves a margin under the 6 m/s² action
    scale for the lane keeping's corrections (4 episodes of v14: 1608 against 1572 at 5.5).
[2] Gaps of 8 m and 0.6 s both ways pass more (10 episodes of v10: 1629 against 1152;
    v14, 4 episodes: 1608 against 1600) but leave a network that copies the rule (distil
    --teacher cruise) too little room: its merges back into a dense traveling lane
    crashed in 9 of 10 episodes of v12. Out into the passing lane only, they keep most
    of the gain (3 episodes each, seeds 1000-1002: v10 1724, v14 1615, highway-dense
    1520, v12 1861, none crashed).
[3] SUMO's cars brake at up to 4.5 m/s²; asking at most 2.5 of a car behind instead of
    1.5 lets the rule pull out in front of the 130 km/h lane of highway-dense (3
    episodes, seeds 1000-1002: 1629 against 1520; v03 and v11 unchanged, none crashed).
    With [2], on the validation grid and the shipped four (10 episodes each, seeds 1000):
    clean, ahead of SUMO's driver and keep-lane in all 18 rows (17 before; highway-dense
    1544 against 1512, v10 1839 against 1152).
[4] A copy of the rule misjudges a leader's speed by a km/h or two; with one threshold
    both ways, v12's 100 km/h traveling lane (1 km/h over it) had the session-15 student
    change lanes 27 times an episode. With [5] (3 episodes, seeds 1000-1002, against
    both off): v14 1647 against 1615, v09 1778 against 1754, v12 1875 against 1861, v10
    1855 against 1847, highway-dense, v03, v11 within 4. On the grid and the shipped four
    (10 episodes each, seeds 1000): clean, 17 rows; v05-dense-slow 340 against keep-lane's
    351 (352 before).
[5] IDM's usual δ = 4 is flat at the desired speed: an action 0.05 low (the session-15
    student's bias on a free road) settles 2.7 km/h under it; at δ = 16, 0.6 km/h
    (v06-sparse-fast, 2 episodes, with that bias: 1990 at δ = 4, 1998 at 16; 1998-1999
    without). Its equilibrium gap is shorter too: at 100 km/h behind a 100 km/h car
    49 m instead of 78 (1.5 s is IDM's T).
[6] highway-paper's risk term sees a car within ~40 m (exp(-x²/400)): behind a 60 km/h
    leader IDM's 2 m + 1.5 s keeps 27 m, and the risk term stays near 0.6. A 30 m floor on
    the desired gap (above ~70 km/h IDM's own gap is longer): 3 episodes, seeds 1000-1002,
    against none: v05-dense-slow 554 against 340, v08 1818 / 1825, v14 1634 / 1647, v01
    1911 / 1913; 40 m: v05 579, highway-dense 1709 / 1634, v03 1536 / 1499, v11 1299 /
    1300, but v08 1798, v14 1620, v01 1898. With 30 m on the grid and the shipped four (10
    episodes each, seeds 1000 and 2000): clean, all 18 rows on both (17 before); v05 556
    and 554 against 340 and 343, highway-dense +40 and +37, v10 -14 and -18, every other
    cell within 8 of before.
"""

from __future__ import annotations

import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.observation import Surroundings
from sumo_rl_drive.policies.keep_lane import LaneKeepingDriver, action_toward_lane, lateral_speed
from sumo_rl_drive.sim.cars import CAR_LENGTH_M
from sumo_rl_drive.sim.road import Projection, RoadGeometry
from sumo_rl_drive.units import MS_PER_KMH


class CruiseDriver:
    """Lane keeping, IDM, a curve speed limit and rule-based overtaking (see the module)."""

    def __init__(
        self,
        desired_speed_kmh: float = 110.0,
        curve_accel: float = 5.8,  # lateral acceleration allowed on curves [m/s²] [1]
        curve_decel: float = 1.5,  # braking toward a curve ahead [m/s²]
        # a leader this much under the desired speed is passed: with highway-paper's
        # reward the passing lane (lane term 0.90 against 0.95) pays only if the
        # traveling lane's speed term falls below 0.90/0.95, i.e. 10.4 km/h under 110
        slower_kmh: float = 11.0,
        # back from the passing lane only behind a leader this much faster still: between
        # the two thresholds it keeps the lane it is in, so that a copy whose thresholds
        # are a little off does not go back and forth [4]
        return_margin_kmh: float = 4.0,
        lookahead_s: float = 5.0,  # leaders within this time gap count [s]
        rear_decel: float = 2.5,  # a car behind in the target lane brakes at most this [m/s²] [3]
        min_gap_m: float = 10.0,  # bumper gap needed ahead and behind in the target lane [m] [2]
        rear_headway_s: float = 0.8,  # ... plus this time gap at the rear car's speed [s]
        pass_gap_m: float = 8.0,  # min_gap_m for a move into the passing lane [m] [2]
        pass_headway_s: float = 0.6,  # rear_headway_s for a move into the passing lane [s]
        dt_ahead: float = 0.1,  # the curvature is read this far ahead (steering lag) [s]
        abort_share: float = 0.5,  # a move goes on while gaps are this share of the need
        accel_exponent: float = 16.0,  # IDM δ: stiff at the desired speed [5]
        follow_gap_m: float = 30.0,  # IDM's desired gap is at least this [m] [6]
    ) -> None:
        self.dt_ahead, self.abort_share = dt_ahead, abort_share
        self.v0 = desired_speed_kmh * MS_PER_KMH
        self.curve_accel, self.curve_decel = curve_accel, curve_decel
        self.slower = slower_kmh * MS_PER_KMH
        self.return_margin = return_margin_kmh * MS_PER_KMH
        self.lookahead_s, self.rear_decel = lookahead_s, rear_decel
        # (bumper gap [m], rear time gap [s]) needed to move into lane 0 and lane 1
        self.gaps = ((min_gap_m, rear_headway_s), (pass_gap_m, pass_headway_s))
        self.keep = tuple(
            LaneKeepingDriver(
                k, desired_speed_kmh, accel_exponent=accel_exponent, follow_gap_m=follow_gap_m
            )
            for k in (0, 1)
        )
        self.target: int | None = None  # the lane it drives toward
        self.lane_changes = 0
        self._held_traveling = False  # the last act kept the traveling lane, no move under way
        self._curvature: tuple[RoadGeometry, np.ndarray, np.ndarray] | None = None

    def act(self, env: HighwayCruiseEnv) -> np.ndarray:
        """The action in [-1, 1]² for :meth:`accelerations` (in the env's lane frame the
        lateral action names the target lane's centre)."""
        a_x, a_y = self.accelerations(env)
        return action_toward_lane(env, a_x, a_y, self.target or 0)

    def accelerations(self, env: HighwayCruiseEnv) -> tuple[float, float]:
        """Desired (a_x, a_y) in the ego's local frame [m/s²]."""
        g, st = env.geometry, env.ego.state
        proj = g.project(st.x, st.y)
        lane = 0 if g.lane_offset(proj.d) < 0 else 1
        if self.target is None or env.episode_steps == 0:
            self.target = lane
        moving = self.target != lane  # a move under way goes on if the target lane's gaps do
        self.target = self._choose_lane(env, lane, self.target)
        self._held_traveling = lane == 0 and self.target == 0 and not moving
        a_x = self.keep[self.target].accelerations(env)[0]
        if self.target != lane:  # mid-change: also stay behind the leader it leaves
            a_x = min(a_x, self.keep[lane].accelerations(env)[0])
        return min(a_x, self._curve_accel_x(g, proj.s, st.speed)), self._lateral(env, proj)

    def sees_only_its_leader(self, env: HighwayCruiseEnv) -> bool:
        """Whether the last :meth:`act` (on ``env`` as it is now) would have been the same
        whatever the cars but its leader (the traveling lane's nearest ahead): the traveling
        lane held, no move under way, no leader slow enough to pass, so the lane choice did
        not look across and IDM followed that leader alone (cars behind, farther ahead, in
        the passing lane: unseen). Asked only by ``distil``, not on every step."""
        near, v = env.surroundings, env.ego.state.speed
        if not self._held_traveling or near is None:
            return False
        return not self._too_slow(_leader_speed(near, 0, v, self._half(env), self._reach(v)))

    def _lateral(self, env: HighwayCruiseEnv, proj: Projection) -> float:
        """Lateral acceleration toward the target lane's centre [m/s², + left]: the road's
        ``v²·κ`` a step ahead (the exact table; :class:`LaneKeepingDriver` reads a wide
        window further ahead and turns in ~2 m early on 120 m curves) plus PD."""
        g, st = env.geometry, env.ego.state
        s_table, k_table = self._curvature_table(g)
        v = st.speed
        k = float(np.interp(proj.s + v * self.dt_ahead, s_table, k_table, period=g.length))
        err = proj.d - g.lane_centre_d(self.target or 0)
        keep = self.keep[0]
        return v * v * k - keep.kp * err - keep.kd * lateral_speed(st, proj.road_heading)

    # ------------------------------------------------------------------ speed
    def _curve_accel_x(self, g: RoadGeometry, s: float, v: float) -> float:
        """The longitudinal acceleration that keeps to the curve speed limit ahead [m/s²]."""
        s_table, k_table = self._curvature_table(g)
        reach = v * v / (2 * self.curve_decel) + 30.0  # braking distance plus a margin [m]
        ahead = np.arange(0.0, reach, 5.0)
        k = np.abs(np.interp(s + ahead, s_table, k_table, period=g.length))
        v_curve = np.sqrt(self.curve_accel / np.maximum(k, 1e-6))
        allowed = float(np.min(np.sqrt(v_curve**2 + 2 * self.curve_decel * ahead)))
        return 2.0 * (allowed - v)  # a P controller on the allowed speed [1/s]

    def _curvature_table(self, g: RoadGeometry) -> tuple[np.ndarray, np.ndarray]:
        if self._curvature is None or self._curvature[0] is not g:
            s, k = g.curvature_table(spacing=2.0)
            self._curvature = (g, s, k)
        return self._curvature[1], self._curvature[2]

    # ------------------------------------------------------------------ lanes
    def _choose_lane(self, env: HighwayCruiseEnv, lane: int, target: int) -> int:
        near = env.surroundings
        if near is None:
            return target
        v, half = env.ego.state.speed, self._half(env)
        if target != lane:  # changing: go on unless the gap has closed to half of the need
            return target if self._gap_ok(near, target, v, half, self.abort_share) else lane
        want = self._wanted_lane(near, lane, v, half)
        if want != lane and self._gap_ok(near, want, v, half):
            self.lane_changes += 1
            return want
        return lane

    def _wanted_lane(self, near: Surroundings, lane: int, v: float, half: float) -> int:
        """The lane it would rather be in, ignoring the gap."""
        lead = {k: _leader_speed(near, k, v, half, self._reach(v)) for k in (0, 1)}
        if lane == 0:
            slow = self._too_slow(lead[0])
            better = lead[1] is None or (lead[0] is not None and lead[1] > lead[0] + 2.0)
            return 1 if slow and better else 0
        # passing lane: back when the traveling lane ahead lets it drive its desired speed
        # (not its speed now: behind the car it passes it would return at once)
        free = lead[0] is None or lead[0] >= self.v0 - self.slower + self.return_margin
        return 0 if free else 1

    @staticmethod
    def _half(env: HighwayCruiseEnv) -> float:
        """The ego's and a car's half lengths [m]: centre distance minus bumper gap."""
        return (env.params.length + CAR_LENGTH_M) / 2

    def _reach(self, v: float) -> float:
        """How far ahead a leader counts [m] (``lookahead_s``, at least 40 m)."""
        return max(40.0, self.lookahead_s * max(v, self.v0))

    def _too_slow(self, leader_speed: float | None) -> bool:
        """Whether a traveling-lane leader at this speed [m/s] (None: none) is worth
        passing; judged against the desired speed: behind it, the ego drives the leader's."""
        return leader_speed is not None and leader_speed < self.v0 - self.slower

    def _gap_ok(
        self, near: Surroundings, lane: int, v: float, half: float, share: float = 1.0
    ) -> bool:
        """Whether the ego fits into ``lane`` now (see the module docstring), with
        ``share`` of the gaps it needs to start a move."""
        min_gap, rear_headway = self.gaps[lane]
        for (x, _), rel, car_lane in zip(near.xy, near.rel_speed, near.lanes, strict=False):
            if car_lane != lane:
                continue
            gap = abs(x) - half  # bumper to bumper [m]
            if gap < min_gap:
                return False
            if x < 0:  # behind: closing at rel, it must stay behind braking gently
                v_rear = v + rel
                need = min_gap + rear_headway * v_rear
                if rel > 0:
                    need += rel * rel / (2 * self.rear_decel)
            else:  # ahead: if slower, the ego must not have to brake hard behind it
                need = min_gap + 0.5 * v
                if rel < 0:
                    need += rel * rel / (2 * self.rear_decel)
            if gap < share * need:
                return False
        return True


def _leader_speed(
    near: Surroundings, lane: int, v: float, half: float, reach: float
) -> float | None:
    """Speed of the nearest car ahead in ``lane`` within ``reach`` [m/s], None if none."""
    best: tuple[float, float] | None = None
    for (x, _), rel, car_lane in zip(near.xy, near.rel_speed, near.lanes, strict=False):
        if car_lane == lane and x > 0 and x - half < reach and (best is None or x < best[0]):
            best = (x, v + rel)
    return None if best is None else best[1]
