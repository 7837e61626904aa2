"""``sumo_rl_drive/HighwayCruise-v0``: highway cruising on a SUMO ring (docs/design.md, One step).

One ``step`` is one co-simulation step: the action ``(a_x, a_y) ∈ [-1, 1]²`` is scaled
to a local-frame acceleration [m/s²] (``a_y`` mirrored in right-hand traffic, like the
observation: see :mod:`sumo_rl_drive.env.observation`), the controller and vehicle model
move the ego, the bridge writes its pose into SUMO and advances it, and the env reads the
surroundings, checks collision and leaving the road, and scores the step with the
scenario's reward.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sumo_rl_drive.builtin import DEFAULT_SCENARIO, resolve_scenario
from sumo_rl_drive.env.observation import (
    OBS_CLIP,
    NearCars,
    Surroundings,
    lane_neighbours,
    lateral_sign,
    nearest_cars,
    observation_vector,
    ray_fan,
    surroundings_of,
    wrap_angle,
)
from sumo_rl_drive.env.preview import CurvaturePreview, preview_edges
from sumo_rl_drive.env.settings import (
    ACTION_FRAMES,
    EGO_DRIVERS,
    LANE_CHOICE_BAND,
    LANE_FRAMES,
    PAPER_OBSERVATION,
    ActionFrame,
    EgoDriver,
    ObservationSettings,
)
from sumo_rl_drive.reward.items import step_data
from sumo_rl_drive.scenario import Scenario
from sumo_rl_drive.scenario_set import ScenarioSet, as_set, load_scenario_or_set
from sumo_rl_drive.sim.bridge import Snapshot, SumoBridge
from sumo_rl_drive.sim.cars import CAR_LENGTH_M, CAR_WIDTH_M, centre_of
from sumo_rl_drive.sim.footprint import lateral_extent, overlap
from sumo_rl_drive.sim.road import Projection, road_geometry
from sumo_rl_drive.sim.routes import TrafficPlan, plan_traffic
from sumo_rl_drive.units import KMH_PER_MS
from sumo_rl_drive.vehicle.controller import EgoVehicle
from sumo_rl_drive.vehicle.model import KinematicBicycle, VehicleState

LANE_KP, LANE_KD = 0.6, 1.6
"""The lane frame's PD on the offset [1/s²] and its rate [1/s]: the ``keep-lane`` rule's
gains (:class:`~sumo_rl_drive.policies.keep_lane.LaneKeepingDriver`), a little over
critically damped (poles at -0.6 and -1.0 /s: a 3.5 m lane change settles in ~6 s)."""


class HighwayCruiseEnv(gym.Env[np.ndarray, np.ndarray]):
    """Gymnasium env around one SUMO simulation (started on the first ``reset``).

    Episodes: once ``step`` has returned ``terminated`` or ``truncated``, the next
    ``step`` raises ``RuntimeError`` until ``reset()`` starts a new episode (as it does
    before the first ``reset()`` and after ``close()``).

    Seeding: ``reset(seed=s)`` seeds the env's RNG (traffic, ego start) and starts a
    fresh SUMO with a seed drawn from it, so the same ``s`` gives the same episode.
    ``reset()`` without a seed continues the RNG; only on an env whose RNG does not
    exist yet (the first reset of a new env) it seeds with the scenario's ``seed``,
    exactly as ``reset(seed=scenario.seed)`` would, so a new env's first episode is
    reproducible. (Vector envs reset without a seed therefore start alike: pass one.)

    Scenario sets (:mod:`sumo_rl_drive.scenario_set`): each ``reset`` draws the episode's
    member from the env's RNG; ``scenario`` and ``geometry`` are the current member's, and
    SUMO restarts (with a seed drawn from the RNG) only when the network changes.

    Copies: an env whose SUMO does not run (never reset, or closed) can be pickled and
    deep-copied; the copy starts its own SUMO on its first ``reset``. A running env
    cannot: ``copy.deepcopy`` and ``pickle.dumps`` raise ``TypeError`` (libsumo's live
    simulation cannot be copied), so copy it before ``reset()`` or after ``close()``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | Scenario | ScenarioSet = DEFAULT_SCENARIO,
        render_mode: str | None = None,
        ego_driver: EgoDriver = "policy",
        action_frame: ActionFrame = "vehicle",
        observation: ObservationSettings = PAPER_OBSERVATION,
        lane_choice_band: float = LANE_CHOICE_BAND,
    ):
        """``ego_driver="sumo"`` lets SUMO's own models drive the ego (the ``sumo``
        baseline): actions are ignored and the step is scored with SUMO's motion.

        ``action_frame``: what the lateral action means (:mod:`sumo_rl_drive.env.settings`;
        ``"road"`` is a curvature feed-forward, as lateral controllers of real cars have;
        ``"lane"`` a track position held by the env's lane controller, ``"lane-choice"``
        a lane whose centre it holds: beyond ±``lane_choice_band`` a lateral action picks
        the passing or the traveling lane, within it keeps the lane picked last).
        ``info["accel_y"]`` and the reward see the total.

        ``observation``: the observation's optional parts
        (:class:`~sumo_rl_drive.env.settings.ObservationSettings`): its edge-ray fan [deg,
        + to the left] (:func:`~sumo_rl_drive.env.observation.ray_fan`; default the
        paper's -90…+90 by 20), the window edges [m ahead] of the curvature preview
        (:mod:`sumo_rl_drive.env.preview`; None: none) and the lane block.
        """
        self.scenarios = as_set(  # a file, or a shipped name (sumo_rl_drive/builtin.py)
            scenario
            if isinstance(scenario, Scenario | ScenarioSet)
            else load_scenario_or_set(resolve_scenario(scenario))
        )
        self.scenario = self.scenarios.members[0]  # the current episode's member
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r}: allowed {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        self.reward_spec = self.scenario.reward_spec()
        self.params = self.scenario.ego.vehicle_params()
        try:
            self._ray_angles = tuple(ray_fan(observation.ray_angles_deg).tolist())  # [rad]
        except ValueError as exc:
            raise ValueError(f"ray_angles_deg: {exc}") from None
        try:
            self._preview_edges = preview_edges(observation.curvature_preview_m)
        except ValueError as exc:
            raise ValueError(f"curvature_preview_m: {exc}") from None
        self.observation_settings = observation
        self.ego = EgoVehicle(KinematicBicycle(self.params))
        scale = self.scenario.ego.action_scale
        self.action_scale = np.array([scale.accel_x, scale.accel_y])  # [m/s²]
        self._scale_x = float(scale.accel_x)
        self.dt = self.scenario.episode.step_length_s
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            -OBS_CLIP,
            OBS_CLIP,
            shape=(observation.size,),
            dtype=np.float32,
        )
        if ego_driver not in EGO_DRIVERS:
            raise ValueError(f"ego_driver {ego_driver!r}: allowed 'policy', 'sumo'")
        self.sumo_drives_ego = ego_driver == "sumo"
        if action_frame not in ACTION_FRAMES:
            raise ValueError(f"action_frame {action_frame!r}: allowed {ACTION_FRAMES}")
        self.action_frame = action_frame
        if not 0.0 <= lane_choice_band < 1.0:
            raise ValueError(f"lane_choice_band {lane_choice_band}: must be in [0, 1)")
        self.lane_choice_band = lane_choice_band
        self._proj: Projection | None = None  # the ego's projection at the last observation
        self._lane_choice = 0  # the lane frame "lane-choice" steers to: 0 traveling, 1 passing
        self._use_road(self.scenario)
        self.max_steps = self.scenario.episode.max_steps
        self.bridge = SumoBridge(
            self.scenario,
            self.geometry,
            self.params.length,
            self.params.width,
            self.sumo_drives_ego,
        )
        self._episode = 0
        self._steps = 0
        self._episode_over = False  # the last step terminated or truncated: reset() next
        self._t0 = 0.0
        self._prev_accel = (0.0, 0.0)
        self._snapshot: Snapshot | None = None
        self._near_cars: NearCars | None = None  # the cars observed at the last step
        self._near: Surroundings | None = None  # the same as Surroundings, once asked for
        self.plan: TrafficPlan | None = None

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None and self._np_random is None:
            seed = self.scenario.seed  # a new env's default seed (the class docstring)
        super().reset(seed=seed)
        member = self.scenarios.draw(self.np_random)
        restart = member is not self.scenario and self._use(member)
        if seed is not None or not self.bridge.running or restart:
            # SUMO's own seed, derived from the env's: a fresh simulation per explicit seed.
            self.bridge.start(int(self.np_random.integers(2**31 - 1)))
            self._episode = 0
        self._episode += 1
        plan = plan_traffic(self.scenario, self.geometry, self.np_random, tag=f"e{self._episode}")
        self.plan = plan
        d = self.geometry.lane_centre_d(plan.ego.lane)
        x, y, heading = self.geometry.point_at(plan.ego.s, d)
        self.ego.reset(VehicleState(x, y, heading, plan.ego.speed))
        self._lane_choice = plan.ego.lane
        snap = self.bridge.reset(plan, x, y, heading)
        self._t0 = snap.time  # the episode's time 0: sim_time_s = 0.1·k after k steps
        self._steps = 0
        self._episode_over = False
        self._prev_accel = (0.0, 0.0)
        obs, _, info = self._observe(snap, 0.0, 0.0)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._snapshot is None or not self.bridge.running:
            raise RuntimeError("call reset() before step()")
        if self._episode_over:
            raise RuntimeError(
                "the episode has ended (the last step terminated or truncated): "
                "call reset() before step()"
            )
        if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
            u_x, u_y = action.tolist()  # the common case, as the general one converts it
        else:
            act = np.asarray(action, dtype=float).reshape(-1)
            if act.shape != (2,):
                raise ValueError(f"action must have shape (2,), got {np.shape(action)}")
            u_x, u_y = act.tolist()
        if not (math.isfinite(u_x) and math.isfinite(u_y)):
            raise ValueError(f"action must be finite, got {[u_x, u_y]}")
        u_x = -1.0 if u_x < -1.0 else (1.0 if u_x > 1.0 else u_x)  # clipped to [-1, 1]
        a_x = u_x * self._scale_x  # [m/s²]
        if self.sumo_drives_ego:
            snap = self.bridge.step(0.0, 0.0, 0.0)
            a_x, a_y = self._adopt_sumo_ego(snap)
        else:
            u_y = -1.0 if u_y < -1.0 else (1.0 if u_y > 1.0 else u_y)
            if self.action_frame == "lane-choice":  # the step picks the lane, then steers
                self._lane_choice = self._chosen_lane(u_y)
            a_y = self._lateral_accel(u_y)
            state = self.ego.step(a_x, a_y, self.dt)
            snap = self.bridge.step(state.x, state.y, state.yaw)
        self._steps += 1
        obs, terms, info = self._observe(snap, a_x, a_y)
        terminated = bool(info["collision"] or info["offroad"])
        truncated = not terminated and self._steps >= self.max_steps
        self._episode_over = terminated or truncated
        reward = self.reward_spec.reward(terms, terminated)
        self._prev_accel = (a_x, a_y)
        return obs, float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from sumo_rl_drive.env.render import draw_frame

        return draw_frame(self.geometry, self.ego.state, self.params, self.nearby_cars)

    def close(self) -> None:
        self.bridge.close()
        self._snapshot = None

    # ------------------------------------------------------------------ hooks
    def _observe(
        self, snap: Snapshot, a_x: float, a_y: float
    ) -> tuple[np.ndarray, float, dict[str, Any]]:
        state = self.ego.state
        geometry = self.geometry
        # after the first step the car is within a few metres of where it was
        near_s = self._proj.s if self._steps and self._proj is not None else None
        proj = geometry.project(state.x, state.y, near_s)
        self._proj = proj
        p = geometry.lane_offset(proj.d)
        lane = 0 if p < 0 else 1
        length = self.params.length
        cars = nearest_cars(state, length, lane, snap.cars)
        ids, xs, ys, rel_speed, lanes, leader_gap = cars
        velocity = state.velocity
        tail = [] if self._preview is None else self._preview.values(proj.s)
        if self.observation_settings.lane_neighbours:
            tail += lane_neighbours(xs, rel_speed, lanes, (length + CAR_LENGTH_M) / 2)
        obs = observation_vector(
            geometry, state, proj, xs, ys, rel_speed, velocity, self._ray_angles, tail
        )
        heading_error = wrap_angle(state.yaw - proj.road_heading)
        collision = snap.sumo_collision or self._overlaps(state, ids, xs, ys, snap)
        lo, hi = lateral_extent(proj.d, heading_error, length, self.params.width)
        half_width = geometry.half_width
        edge_margin = min(lo + half_width, half_width - hi)
        offroad = edge_margin < 0
        v_x, v_y = velocity
        prev_accel_x, prev_accel_y = self._prev_accel
        data = step_data(  # StepData(...) by position, at half its cost (every step)
            v_x * KMH_PER_MS,  # speed_kmh
            v_y,  # lateral_speed
            p,  # lane_offset
            heading_error,
            a_x,  # accel_x
            a_y,  # accel_y
            prev_accel_x,
            prev_accel_y,
            self.dt,
            list(zip(xs, ys, strict=True)),  # others_xy, as (x, y) pairs
            rel_speed,  # others_rel_speed
            leader_gap,  # leader_gap_m
            edge_margin,  # edge_margin_m
        )
        terms = self.reward_spec.evaluate(data)
        # the Surroundings (arrays) are built only when asked for (surroundings)
        self._snapshot, self._near_cars, self._near = snap, cars, None
        info = {
            "speed_kmh": data.speed_kmh,
            "lane_offset": p,
            "lane_index": lane,
            "collision": bool(collision),
            "offroad": bool(offroad),
            "sim_time_s": round(snap.time - self._t0, 6),
            "ring_s": proj.s,
            "heading_error": heading_error,
            "leader_gap_m": leader_gap,
            "edge_margin_m": edge_margin,
            "accel_x": a_x,
            "accel_y": a_y,
            "reward_tmp": terms.r_tmp,
            "items": terms.items,
            "evaluation": terms.evaluation,
        }
        return obs, terms.r_tmp, info

    def _use(self, member: Scenario) -> bool:
        """Make ``member`` the current scenario; whether SUMO must restart for it."""
        network = self.scenario.network_path
        self.scenario = member
        if member.network_path != network:
            self._use_road(member)
        self.max_steps = member.episode.max_steps
        return self.bridge.use(member, self.geometry)

    def _use_road(self, member: Scenario) -> None:
        """Take ``member``'s network (members share the ego and its action scales)."""
        self.geometry = road_geometry(member.network_path)
        self.lateral_sign = lateral_sign(self.geometry)  # +1 left-hand, -1 right-hand
        self._scale_y = self.lateral_sign * float(member.ego.action_scale.accel_y)  # to the left
        self._curvature = (
            None if self.action_frame == "vehicle" else self.geometry.curvature_table()
        )
        # the lane frame's a_y = ±1: the track position where the car's side meets the edge
        self._lane_reach = 1.0 - self.params.width / (2.0 * self.geometry.half_width)
        edges = self._preview_edges
        self._preview = None if edges is None else CurvaturePreview(self.geometry, edges)

    def _adopt_sumo_ego(self, snap: Snapshot) -> tuple[float, float]:
        """Take the SUMO-driven ego's pose; returns its (a_x, a_y) over the step [m/s²]."""
        car, prev = snap.ego, self.ego.state
        if car is None:
            raise RuntimeError("SUMO did not report the ego")
        x, y = centre_of(car.x, car.y, car.heading, self.params.length)
        a_x = (car.speed - prev.speed) / self.dt
        a_y = car.speed * wrap_angle(car.heading - prev.yaw) / self.dt
        self.ego.state = VehicleState(
            x, y, car.heading, car.speed, accel=a_x, cg_ratio=prev.cg_ratio
        )
        return a_x, a_y

    def frame_lateral_accel(self) -> float:
        """What the road and lane frames add to the lateral action now [m/s², + to the
        left]: the road's ``v²·κ`` at the ego (0 in the vehicle frame). (Read further
        ahead, the turn-in starts early and the car cuts into the inside lane; in the lane
        frame on the 200 m ring at 110 km/h, 0.1 s ahead tracks the lane centre within
        0.3 m, at the ego within 0.11 m.)"""
        if self._curvature is None:
            return 0.0
        s_table, k_table = self._curvature
        v = self.ego.state.speed
        k = np.interp(self._projection().s, s_table, k_table, period=self.geometry.length)
        return v * v * float(k)

    def _projection(self) -> Projection:
        """The ego's projection at the last observation."""
        if self._proj is None:
            raise RuntimeError("call reset() before step()")
        return self._proj

    def _lane_state(self) -> tuple[float, float]:
        """The ego's lateral offset ``d`` [m] and how fast it grows [m/s], + to the left."""
        proj, st = self._projection(), self.ego.state
        return proj.d, st.speed * math.sin(st.yaw + st.beta - proj.road_heading)

    def _lateral_accel(self, u_y: float) -> float:
        """The lateral acceleration [m/s², ego frame, + to the left] that the clipped
        action ``u_y`` asks for now, in the env's action frame."""
        if self.action_frame not in LANE_FRAMES:
            return u_y * self._scale_y + self.frame_lateral_accel()
        d, d_dot = self._lane_state()
        g = self.geometry
        if self.action_frame == "lane-choice":
            target = g.lane_centre_d(self._chosen_lane(u_y))
        else:
            target = u_y * self._lane_reach * g.half_width * g.passing_sign  # p to d [m]
        limit = abs(self._scale_y)
        pd = -LANE_KP * (d - target) - LANE_KD * d_dot
        return self.frame_lateral_accel() + min(max(pd, -limit), limit)

    def action_for(self, a_x: float, a_y: float) -> tuple[float, float]:
        """The action, unclipped, that asks for ``(a_x, a_y)`` now [m/s², ego frame, ``a_y``
        + to the left]: the inverse of :meth:`step`'s scaling (the action frame's share
        taken off ``a_y``, which is mirrored in right-hand traffic; in the lane frame the
        track position whose lane controller output is ``a_y``, where it is not clipped)."""
        u_x = a_x / float(self.action_scale[0])
        if self.action_frame in LANE_FRAMES:
            d, d_dot = self._lane_state()
            pd = a_y - self.frame_lateral_accel()
            return u_x, self.lane_action(d + (pd + LANE_KD * d_dot) / LANE_KP)
        a_y -= self.frame_lateral_accel()
        return u_x, self.lateral_sign * a_y / float(self.action_scale[1])

    def lane_action(self, d: float) -> float:
        """The lane frame's lateral action, unclipped, that steers to the lateral offset
        ``d`` [m from the centre line, + to the left]; in ``lane-choice`` the one that
        picks the lane nearer to ``d`` (the lane frame's action for its centre)."""
        g = self.geometry
        if self.action_frame == "lane-choice":
            d = g.lane_centre_d(1 if g.lane_offset(d) > 0 else 0)
        return g.lane_offset(d) / self._lane_reach

    def _chosen_lane(self, u_y: float) -> int:
        """The lane ``lane-choice``'s lateral action ``u_y`` picks (0 traveling, 1 passing)."""
        if u_y > self.lane_choice_band:
            return 1
        return 0 if u_y < -self.lane_choice_band else self._lane_choice

    def lateral_accel_of(self, action: np.ndarray) -> float:
        """The lateral acceleration [m/s², ego frame, + to the left] that ``step(action)``
        would ask for now, the action frame's share included."""
        return self._lateral_accel(min(max(float(action[1]), -1.0), 1.0))

    def _overlaps(
        self,
        state: VehicleState,
        ids: Sequence[str],
        xs: Sequence[float],
        ys: Sequence[float],
        snap: Snapshot,
    ) -> bool:
        """Whether the ego's footprint overlaps an observed car's (ego-frame centres
        ``xs``, ``ys`` of the cars ``ids``, nearest first)."""
        reach = (self.params.length + CAR_LENGTH_M) / 2 + 1.0
        if not ids or xs[0] * xs[0] + ys[0] * ys[0] > reach * reach + 10.0:
            # nearest first: no car has x² + y² < reach² + 9, so none is in the box below
            # (1 m² to spare: the order is by the world-frame distance, rounded differently)
            return False
        for vid, x, y in zip(ids, xs, ys, strict=True):
            if -reach < x < reach and -3.0 < y < 3.0:  # |x| < reach, |y| < 3 m
                ego = (state.x, state.y, state.yaw, self.params.length, self.params.width)
                car = snap.cars[vid]
                cx, cy = centre_of(car.x, car.y, car.heading)
                if overlap(ego, (cx, cy, car.heading, CAR_LENGTH_M, CAR_WIDTH_M)):
                    return True
        return False

    # ------------------------------------------------------------------ helpers
    @property
    def episode_steps(self) -> int:
        """Steps taken in the current episode."""
        return self._steps

    @property
    def nearby_cars(self) -> dict[str, Any]:
        """Background cars within 200 m at the last step (SUMO's view: front bumpers)."""
        return self._snapshot.cars if self._snapshot is not None else {}

    @property
    def surroundings(self) -> Surroundings | None:
        """The cars observed at the last step."""
        if self._near is None and self._near_cars is not None:
            self._near = surroundings_of(self._near_cars)
        return self._near
