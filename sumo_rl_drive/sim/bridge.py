"""The libsumo bridge: one object owns the SUMO simulation of its process.

libsumo runs SUMO inside this process (one simulation per process, not thread-safe), so
parallel simulations are separate processes. The bridge imports libsumo only when it
starts, resets episodes without restarting SUMO (new vehicles, same simulation), writes
the ego's pose with ``moveToXY`` every step, and reads the ego's surroundings through one
context subscription.

The pose it writes keeps the ego's front bumper off the ring's junctions
(:func:`clear_of_junctions`): SUMO 1.28's ``moveToXY`` maps a point just beyond the end of
a junction's short internal lanes onto the internal edge but on no lane, and the next
``simulationStep`` segfaults. Should the ego still end up on no lane, the next
:meth:`SumoBridge.step` raises :class:`SimulationError` instead of stepping SUMO.
"""

from __future__ import annotations

import math
import tempfile
import time
import weakref
from collections.abc import Callable
from operator import itemgetter
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from sumo_rl_drive.errors import SimulationError
from sumo_rl_drive.scenario import Scenario
from sumo_rl_drive.sim.cars import front_of
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.sim.routes import (
    EGO_SUMO_SPEED_KMH,
    EGO_SUMO_TYPE,
    EGO_TYPE,
    TrafficPlan,
    laps_needed,
    nominal_speed,
    route_id,
    vtype_id,
    write_route_file,
)
from sumo_rl_drive.units import KMH_PER_MS

EGO_ID = "ego"
CONTEXT_RANGE_M = 200.0
#: How far, along the road, the ego's front bumper is written clear of a junction's internal
#: edge [m]. On the rings' junctions (internal lanes 0.27-0.30 m long, where a straight meets
#: a curve) SUMO 1.28's ``moveToXY`` (keepRoute 2) maps a front bumper 0.1-0.22 m from the
#: node, on the curve's side, onto the internal edge but on no lane (``getLaneID`` "",
#: position INVALID_DOUBLE); the next ``simulationStep`` then segfaults whenever another
#: vehicle is in the simulation. 0.5 m clears that band with room for heading and lateral
#: offsets; the written bumper moves by at most 0.5 m plus half the junction's length.
JUNCTION_CLEARANCE_M = 0.5
#: Lateral reach of a junction's keep-out zone on either side of the centreline [m].
JUNCTION_REACH_M = 10.0

#: The bridge whose simulation runs in this process (libsumo runs one per process).
_active: weakref.ref[SumoBridge] | None = None


class CarState(NamedTuple):
    """A background car as SUMO reports it (an immutable named tuple: the bridge builds
    one per car every step, a tenth of a frozen dataclass's cost)."""

    x: float  # front bumper, world frame [m]
    y: float  # [m]
    heading: float  # counterclockwise from +x [rad]
    speed: float  # [m/s]
    lane: int  # SUMO lane index (0 traveling, 1 passing)


class Snapshot(NamedTuple):
    """What SUMO tells after one step."""

    time: float  # simulation time [s]
    cars: dict[str, CarState]  # background cars within the context range of the ego
    sumo_collision: bool  # the ego is in SUMO's collision list of this step
    ego: CarState | None = None  # the ego as SUMO has it (only when SUMO drives it)


class JunctionZone(NamedTuple):
    """Where the ego's front bumper is not written (:func:`clear_of_junctions`)."""

    x: float  # the centre of the junction's internal edge on the centreline [m]
    y: float  # [m]
    ux: float  # the road's direction of travel there (unit vector)
    uy: float
    half_length: float  # half the zone's length along the road [m]


def junction_zones(
    geometry: RoadGeometry, clearance: float = JUNCTION_CLEARANCE_M
) -> list[JunctionZone]:
    """One zone per junction of ``geometry``: the gap between consecutive edges (their
    internal edge) with ``clearance`` added on both sides."""
    spans = sorted(geometry.spans, key=lambda sp: sp.s_start)
    zones = []
    for k, span in enumerate(spans):
        a = span.s_end
        b = spans[(k + 1) % len(spans)].s_start
        if b < a:  # the junction after the last edge: it ends at the ring's start
            b += geometry.length
        x, y, heading = geometry.point_at((a + b) / 2)
        zones.append(
            JunctionZone(x, y, math.cos(heading), math.sin(heading), (b - a) / 2 + clearance)
        )
    return zones


def clear_of_junctions(
    x: float, y: float, zones: list[JunctionZone], reach: float = JUNCTION_REACH_M
) -> tuple[float, float]:
    """``(x, y)``, or, inside a junction's zone, the point moved along the road to the
    zone's nearer end (a monotonic map: the order of points along the road is kept)."""
    for cx, cy, ux, uy, half in zones:
        rx, ry = x - cx, y - cy
        along = rx * ux + ry * uy
        if -half < along < half and -reach < rx * uy - ry * ux < reach:
            shift = (half if along >= 0.0 else -half) - along
            return x + shift * ux, y + shift * uy
    return x, y


def sumo_angle(heading: float) -> float:
    """SUMO angle (degrees, clockwise from north) of a math heading [rad]."""
    return (90.0 - math.degrees(heading)) % 360.0


def heading_from_sumo(angle_deg: float) -> float:
    """Math heading [rad] of a SUMO angle [deg]."""
    return math.radians(90.0 - angle_deg)


class SumoBridge:
    """Owns this process's SUMO: start, reset, step, close (also a context manager)."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: RoadGeometry,
        ego_length: float,
        ego_width: float,
        sumo_drives_ego: bool = False,
    ):
        self.scenario = scenario
        self.geometry = geometry
        self.ego_length = ego_length
        self.ego_width = ego_width
        self._sumo: Any = None  # the libsumo module while running
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._vars: list[int] = []
        self._values: Callable[[dict[int, Any]], Any] | None = None  # set by start()
        self._subscribed = False
        self.sumo_drives_ego = sumo_drives_ego
        self._type_speeds: list[float] = []  # the background types' speeds in SUMO [m/s]
        self._junctions: list[JunctionZone] = []  # of the running network, set by start()
        self._ego_lost = ""  # why the ego is on no lane since the last step ("": it is not)

    # ------------------------------------------------------------------ lifecycle
    @property
    def running(self) -> bool:
        return self._sumo is not None

    def start(self, seed: int) -> None:
        """Start SUMO (or reload it with a new seed if it runs).

        libsumo runs one simulation per process: if another bridge of this process runs
        one, that bridge is closed first (its env must be reset before it steps again).
        """
        global _active
        import libsumo  # imported here: never at package import, never in a parent process

        if self._tmp is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="sumo-rl-drive-")
        write_route_file(  # the scenario's: a restart may follow a switch (use())
            Path(self._tmp.name) / "types.rou.xml",
            self.scenario,
            self.geometry,
            self.ego_length,
            self.ego_width,
        )
        traffic = self.scenario.traffic
        self._type_speeds = [nominal_speed(traffic.traveling), nominal_speed(traffic.passing)]
        args = self._args(seed)
        try:
            if self._sumo is not None:
                self._unsubscribe()  # the ego's context subscription goes with the old run
                libsumo.load(args[1:])
            else:
                if libsumo.isLoaded():
                    if _active is None:
                        raise SimulationError(
                            "a SUMO simulation not started by sumo-rl-drive already runs in this "
                            "process (libsumo allows one)"
                        )
                    owner = _active()
                    if owner is not None:
                        owner.close()
                    else:  # its bridge was garbage-collected without close()
                        libsumo.close()
                libsumo.start(args)
        except libsumo.TraCIException as e:
            raise SimulationError(f"SUMO failed to start: {e}") from None
        self._sumo = libsumo
        _active = weakref.ref(self)
        self._subscribed = False
        c = libsumo.constants
        self._vars = [c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_LANE_INDEX]
        self._values = itemgetter(*self._vars)  # a result's values, in that order
        self._junctions = junction_zones(self.geometry)
        self._ego_lost = ""

    def use(self, scenario: Scenario, geometry: RoadGeometry) -> bool:
        """Drive ``scenario`` (on ``geometry``) from the next episode on; whether SUMO
        must be restarted (:meth:`start`) first: a new network, step length or route
        length. Lane speeds alone do not need one (:meth:`reset` sets each episode's)."""
        before = self._simulation_key(self.scenario, self.geometry)
        self.scenario, self.geometry = scenario, geometry
        return self.running and self._simulation_key(scenario, geometry) != before

    @staticmethod
    def _simulation_key(scenario: Scenario, geometry: RoadGeometry) -> tuple[Any, ...]:
        """What the running simulation was loaded with (network, step, route repeats)."""
        laps = laps_needed(scenario, geometry)
        return (scenario.network_path, scenario.episode.step_length_s, laps)

    def _args(self, seed: int) -> list[str]:
        assert self._tmp is not None
        options = {
            "--net-file": str(self.scenario.network_path),
            "--route-files": str(Path(self._tmp.name) / "types.rou.xml"),
            "--step-length": f"{self.scenario.episode.step_length_s:g}",
            "--seed": str(seed),
            "--time-to-teleport": "-1",
            "--collision.action": "warn",
            "--collision.mingap-factor": "0",
            "--collision.check-junctions": "true",
            "--no-step-log": "true",
            "--no-warnings": "true",
            "--duration-log.disable": "true",
            "--lanechange.duration": "3",  # gradual lane changes (only the sumo-driven ego)
        }
        return ["sumo", *(word for pair in options.items() for word in pair)]

    def close(self) -> None:
        """Close SUMO; safe to call twice."""
        global _active
        if self._sumo is not None:
            try:
                self._sumo.close()
            except Exception:  # noqa: BLE001 - closing a dead simulation must not raise
                pass
            self._sumo = None
            if _active is not None and _active() is self:
                _active = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: a bridge that is not running copies as it is; the copy
        writes its own route file when it starts. A running one refuses (``TypeError``,
        like any object pickle cannot take): libsumo's simulation lives inside this
        process and cannot be copied."""
        if self.running:
            raise TypeError(
                "cannot pickle or copy a SumoBridge (or the env that owns it) while its SUMO "
                "simulation runs: libsumo runs the simulation inside this process and it "
                "cannot be copied; copy the env before its first reset() or after close()"
            )
        state = self.__dict__.copy()
        state["_tmp"] = None  # the temporary directory (if any) stays with this bridge
        state["_subscribed"] = False
        return state

    def __enter__(self) -> SumoBridge:
        return self

    def __exit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ episodes
    def reset(self, plan: TrafficPlan, ego_x: float, ego_y: float, ego_heading: float) -> Snapshot:
        """Remove every vehicle, place the plan's cars and the ego, and step once.

        ``ego_x, ego_y`` are the ego's centre [m]; raises :class:`SimulationError` if SUMO
        does not insert every car at once.
        """
        ls = self._need()
        try:
            self._unsubscribe()  # a subscription on a removed vehicle fails the next step
            for vid in ls.vehicle.getIDList():
                ls.vehicle.remove(vid)
            self._ego_lost = ""  # removed before it could step
            ls.simulation.clearPending()
            ls.simulationStep()
            for lane, speed in enumerate(plan.lane_speeds):
                if speed != self._type_speeds[lane]:  # a lane speed drawn from a range
                    # as the route file writes it, so that departSpeed (4 decimals) fits
                    ls.vehicletype.setMaxSpeed(vtype_id(lane), float(f"{speed:.4f}"))
                    self._type_speeds[lane] = speed
            g = self.geometry
            for car in plan.cars:
                edge, pos = g.edge_position(car.s)
                ls.vehicle.add(
                    car.vehicle_id,
                    route_id(edge),
                    vtype_id(car.lane),
                    depart="now",
                    departLane=str(car.lane),
                    departPos=f"{pos:.3f}",
                    departSpeed=f"{car.speed:.4f}",
                )
                ls.vehicle.setLaneChangeMode(car.vehicle_id, 0)
            edge, pos = g.edge_position(plan.ego.s + self.ego_length / 2)
            ego_speed = plan.ego.speed
            if self.sumo_drives_ego:  # SUMO inserts no car above its type's top speed
                ego_speed = min(ego_speed, EGO_SUMO_SPEED_KMH / KMH_PER_MS)
            ls.vehicle.add(
                EGO_ID,
                route_id(edge),
                EGO_SUMO_TYPE if self.sumo_drives_ego else EGO_TYPE,
                depart="now",
                departLane=str(plan.ego.lane),
                departPos=f"{pos:.3f}",
                departSpeed=f"{ego_speed:.4f}",
            )
            if not self.sumo_drives_ego:
                ls.vehicle.setSpeedMode(EGO_ID, 0)
                ls.vehicle.setLaneChangeMode(EGO_ID, 0)
            self._move_ego(ego_x, ego_y, ego_heading)  # forces insertion at the exact pose
            ls.simulationStep()
            missing = len(plan.cars) + 1 - ls.vehicle.getIDCount()
            if missing:
                raise SimulationError(
                    f"SUMO inserted {len(plan.cars) + 1 - missing} of {len(plan.cars) + 1} "
                    "vehicles "
                    f"(pending: {list(ls.simulation.getPendingVehicles())[:5]})"
                )
            ls.vehicle.subscribeContext(
                EGO_ID, ls.constants.CMD_GET_VEHICLE_VARIABLE, CONTEXT_RANGE_M, self._vars
            )
            self._subscribed = True
        except ls.TraCIException as e:
            raise SimulationError(f"SUMO rejected the episode reset: {e}") from None
        return self.step(ego_x, ego_y, ego_heading)

    def step(self, ego_x: float, ego_y: float, ego_heading: float) -> Snapshot:
        """Write the ego's pose (centre [m], heading [rad]), advance SUMO, read the result."""
        ls = self._need()
        if self._ego_lost:
            raise SimulationError(
                f"SUMO lost the ego off every lane ({self._ego_lost}): reset() before stepping on"
            )
        try:
            if not self.sumo_drives_ego:
                self._move_ego(ego_x, ego_y, ego_heading)
            ls.simulationStep()
            collided = EGO_ID in ls.simulation.getCollidingVehiclesIDList()
            raw = ls.vehicle.getContextSubscriptionResults(EGO_ID)
            now = ls.simulation.getTime()
        except ls.TraCIException as e:
            raise SimulationError(f"SUMO failed during a step: {e}") from None
        if EGO_ID not in raw and not self.sumo_drives_ego:
            # on no lane (the ego is in its own context otherwise): far off the road (the
            # env's episode ends there) or on a junction, where the next step would segfault
            fx, fy = front_of(ego_x, ego_y, ego_heading, self.ego_length)
            self._ego_lost = f"t={now:g} s, its front bumper written near x={fx:.2f}, y={fy:.2f} m"
        # CarState(...) and Snapshot(...) without their __new__ call
        new, radians = tuple.__new__, math.radians
        values = self._values
        assert values is not None  # running: start() set it
        cars: dict[str, CarState] = {}
        for vid, r in raw.items():
            (x, y), angle, speed, lane = values(r)
            # the heading as heading_from_sumo computes it
            cars[vid] = new(CarState, (x, y, radians(90.0 - angle), speed, lane))
        ego = cars.pop(EGO_ID, None)
        return new(Snapshot, (now, cars, collided, ego if self.sumo_drives_ego else None))

    def raw_steps_per_s(self, steps: int) -> float:
        """Time ``steps`` bare ``simulationStep`` calls (no ego move, no subscription).

        For benchmarks only: it drops the ego's subscription, so reset() before stepping on.
        """
        ls = self._need()
        self._unsubscribe()
        t0 = time.perf_counter()
        for _ in range(steps):
            ls.simulationStep()
        return steps / (time.perf_counter() - t0)

    def replay_seconds(self, poses: list[tuple[float, float, float]]) -> float:
        """Time the libsumo calls of :meth:`step` alone for each ego pose (centre [m],
        heading [rad]): write the pose, advance, read the collision list and the
        subscription; no conversion of the results. For benchmarks: the least time a
        step that writes the ego with ``moveToXY`` and reads a context subscription costs.
        """
        ls = self._need()
        move, advance = self._move_ego, ls.simulationStep
        colliding = ls.simulation.getCollidingVehiclesIDList
        results = ls.vehicle.getContextSubscriptionResults
        t0 = time.perf_counter()
        for x, y, heading in poses:
            move(x, y, heading)
            advance()
            colliding()
            results(EGO_ID)
        return time.perf_counter() - t0

    def _unsubscribe(self) -> None:
        if self._subscribed:
            ls = self._need()
            ls.vehicle.unsubscribeContext(
                EGO_ID, ls.constants.CMD_GET_VEHICLE_VARIABLE, CONTEXT_RANGE_M
            )
            self._subscribed = False

    def _move_ego(self, x: float, y: float, heading: float) -> None:
        fx, fy = clear_of_junctions(*front_of(x, y, heading, self.ego_length), self._junctions)
        self._sumo.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, sumo_angle(heading), 2)

    def all_cars(self) -> dict[str, CarState]:
        """Every background car (not only those near the ego); slower, for evaluation."""
        ls = self._need()
        v = ls.vehicle
        out = {}
        for vid in v.getIDList():
            if vid == EGO_ID:
                continue
            x, y = v.getPosition(vid)
            out[vid] = CarState(
                x, y, heading_from_sumo(v.getAngle(vid)), v.getSpeed(vid), v.getLaneIndex(vid)
            )
        return out

    def vehicle_count(self) -> int:
        """Vehicles in the simulation, ego included."""
        return int(self._need().vehicle.getIDCount())

    def _need(self) -> Any:
        if self._sumo is None:
            raise SimulationError("SUMO is not running (start() it first, or it was closed)")
        return self._sumo
