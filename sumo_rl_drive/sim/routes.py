"""Background traffic: vehicle types, looping ring routes, and the per-episode placement.

The same :class:`TrafficPlan` is applied to a running SUMO by the bridge (libsumo) and
written as a ``.rou.xml`` by ``sumo-rl-drive scenario build``, so ``sumo-gui`` shows the
traffic that the env drives in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sumo_rl_drive.scenario import LaneTraffic, Scenario, draw_density, draw_speed
from sumo_rl_drive.sim.cars import CAR_LENGTH_M, CAR_MIN_GAP_M, CAR_TAU_S
from sumo_rl_drive.sim.network import RING_EDGES
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.units import KMH_PER_MS

LANES = ("traveling", "passing")
EGO_TYPE = "ego"
#: The ego driven by SUMO's own models (the ``sumo`` baseline): Krauss car following and
#: LC2013 lane changes (lane changes allowed), desired speed 110 km/h.
EGO_SUMO_TYPE = "ego_sumo"
EGO_SUMO_SPEED_KMH = 110.0


@dataclass(frozen=True)
class CarPlacement:
    """One background car at the start of an episode."""

    vehicle_id: str
    lane: int  # 0 traveling, 1 passing
    s: float  # ring coordinate of the car's front bumper [m]
    speed: float  # [m/s]


@dataclass(frozen=True)
class EgoPlacement:
    """The ego's start."""

    lane: int
    s: float  # ring coordinate of the ego's centre [m]
    speed: float  # [m/s]


@dataclass(frozen=True)
class TrafficPlan:
    """Everything placed at an episode's start."""

    ego: EgoPlacement
    cars: tuple[CarPlacement, ...]
    lane_speeds: tuple[float, float]  # this episode's cruising speed per lane [m/s]


def vtype_id(lane: int) -> str:
    """Vehicle type of the background cars of a lane."""
    return f"bg_{LANES[lane]}"


def route_id(edge: str) -> str:
    """The looping route that starts on ``edge``."""
    return f"ring_from_{edge}"


def laps_needed(scenario: Scenario, geometry: RoadGeometry) -> int:
    """Route repeats so that no car reaches its route's end within an episode."""
    t = scenario.traffic
    fastest = max(t.traveling.speed_range[1], t.passing.speed_range[1], 200.0)
    return math.ceil(scenario.episode.length_s * fastest / KMH_PER_MS / geometry.length) + 2


def plan_traffic(
    scenario: Scenario, geometry: RoadGeometry, rng: np.random.Generator, tag: str
) -> TrafficPlan:
    """Draw one episode's placement: evenly spaced cars with a random phase per lane.

    The ego's own lane is phased so that the ego starts midway between two cars.
    ``tag`` makes vehicle ids unique across episodes of one SUMO run.
    """
    start = scenario.ego.start
    ego_lane = int(rng.integers(2)) if start.lane == "random" else LANES.index(start.lane)
    ego_s = (
        float(rng.uniform(0, geometry.length))
        if start.position_m == "random"
        else float(start.position_m) % geometry.length
    )
    sp = start.speed_kmh
    if sp == "random":
        sp = (60.0, 120.0)
    ego_kmh = float(rng.uniform(*sp)) if isinstance(sp, tuple) else float(sp)
    ego = EgoPlacement(ego_lane, ego_s, ego_kmh / KMH_PER_MS)
    cars: list[CarPlacement] = []
    speeds: list[float] = []
    for lane, traffic in enumerate((scenario.traffic.traveling, scenario.traffic.passing)):
        speed = draw_speed(traffic, rng) / KMH_PER_MS
        speeds.append(speed)
        lane_len = geometry.length  # lane centre lengths differ by ±π·w; cars are placed on s
        n = int(round(draw_density(traffic, rng) * lane_len / 1000.0))
        if n == 0:
            continue
        spacing = lane_len / n
        if lane == ego_lane:
            # Ego centre midway between two cars' centres; front bumper = centre + L/2.
            phase = ego_s + spacing / 2 + CAR_LENGTH_M / 2
        else:
            phase = float(rng.uniform(0, spacing))
        for i in range(n):
            s = (phase + i * spacing) % lane_len
            cars.append(CarPlacement(f"{tag}.{LANES[lane][0]}{i}", lane, s, speed))
    return TrafficPlan(ego, tuple(cars), (speeds[0], speeds[1]))


def nominal_speed(traffic: LaneTraffic) -> float:
    """The speed a lane's vehicle type is written with [m/s]: the lane's speed, or the top
    of its range (the bridge sets each episode's own)."""
    return traffic.speed_range[1] / KMH_PER_MS


def types_and_routes_xml(
    scenario: Scenario,
    geometry: RoadGeometry,
    ego_length: float,
    ego_width: float,
    lane_speeds: tuple[float, float] | None = None,
) -> str:
    """The ``<routes>`` body lines: vehicle types (background cars at ``lane_speeds``
    [m/s], default :func:`nominal_speed`) and one looping route per edge."""
    lines = []
    lanes = (scenario.traffic.traveling, scenario.traffic.passing)
    if lane_speeds is None:
        lane_speeds = (nominal_speed(lanes[0]), nominal_speed(lanes[1]))
    for lane, speed in enumerate(lane_speeds):
        lines.append(
            f'    <vType id="{vtype_id(lane)}" length="{CAR_LENGTH_M:g}" '
            f'minGap="{CAR_MIN_GAP_M:g}" '
            f'tau="{CAR_TAU_S:g}" maxSpeed="{speed:.4f}" speedFactor="1" '
            f'speedDev="0" sigma="0" accel="2.6" decel="4.5" emergencyDecel="9" '
            f'lcStrategic="-1" lcCooperative="-1" lcSpeedGain="0" lcKeepRight="0" '
            f'color="{"0.6,0.6,0.9" if lane == 0 else "0.9,0.6,0.3"}"/>'
        )
    lines.append(
        f'    <vType id="{EGO_TYPE}" length="{ego_length:g}" width="{ego_width:g}" minGap="0" '
        f'maxSpeed="70" speedFactor="1" speedDev="0" sigma="0" accel="4" decel="4.5" '
        f'emergencyDecel="9" color="1,0,0"/>'
    )
    lines.append(
        f'    <vType id="{EGO_SUMO_TYPE}" length="{ego_length:g}" width="{ego_width:g}" '
        f'maxSpeed="{EGO_SUMO_SPEED_KMH / KMH_PER_MS:.4f}" speedFactor="1" speedDev="0" sigma="0" '
        f'accel="2.6" decel="4.5" emergencyDecel="9" color="1,0,1"/>'
    )
    laps = laps_needed(scenario, geometry)
    n = len(RING_EDGES)
    for k, edge in enumerate(RING_EDGES):
        edges = " ".join(RING_EDGES[(k + j) % n] for j in range(n))
        lines.append(f'    <route id="{route_id(edge)}" edges="{edges}" repeat="{laps}"/>')
    return "\n".join(lines)


def write_route_file(
    path: Path,
    scenario: Scenario,
    geometry: RoadGeometry,
    ego_length: float,
    ego_width: float,
    plan: TrafficPlan | None = None,
) -> Path:
    """Write types, routes and (with ``plan``) the placed cars and ego, departing at 0."""
    speeds = plan.lane_speeds if plan is not None else None
    body = [types_and_routes_xml(scenario, geometry, ego_length, ego_width, speeds)]
    if plan is not None:
        entries = []
        for car in plan.cars:
            edge, pos = geometry.edge_position(car.s)
            entries.append((edge, pos, car.vehicle_id, vtype_id(car.lane), car.lane, car.speed))
        ego_edge, ego_pos = geometry.edge_position(plan.ego.s + ego_length / 2)
        entries.append((ego_edge, ego_pos, "ego", EGO_TYPE, plan.ego.lane, plan.ego.speed))
        for edge, pos, vid, vt, lane, speed in entries:
            body.append(
                f'    <vehicle id="{vid}" type="{vt}" route="{route_id(edge)}" depart="0" '
                f'departLane="{lane}" departPos="{pos:.2f}" departSpeed="{speed:.3f}"/>'
            )
    text = "<routes>\n" + "\n".join(body) + "\n</routes>\n"
    path.write_text(text, encoding="utf-8")
    return path


def write_sumocfg(
    path: Path, net_file: Path, route_file: Path, step_length: float, seed: int
) -> Path:
    """A ``.sumocfg`` with the options the env runs SUMO with."""
    rel_net = Path(_relpath(net_file, path.parent))
    rel_rou = Path(_relpath(route_file, path.parent))
    path.write_text(
        "<configuration>\n"
        "    <input>\n"
        f'        <net-file value="{rel_net}"/>\n'
        f'        <route-files value="{rel_rou}"/>\n'
        "    </input>\n"
        "    <time>\n"
        f'        <step-length value="{step_length:g}"/>\n'
        "    </time>\n"
        "    <processing>\n"
        '        <time-to-teleport value="-1"/>\n'
        '        <collision.action value="warn"/>\n'
        '        <collision.mingap-factor value="0"/>\n'
        '        <collision.check-junctions value="true"/>\n'
        "    </processing>\n"
        "    <random_number>\n"
        f'        <seed value="{seed}"/>\n'
        "    </random_number>\n"
        "</configuration>\n",
        encoding="utf-8",
    )
    return path


def _relpath(target: Path, start: Path) -> str:
    import os

    return os.path.relpath(target.resolve(), start.resolve())
