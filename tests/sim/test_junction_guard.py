"""The bridge keeps the ego's written front bumper off the rings' junctions.

SUMO 1.28's ``moveToXY`` (keepRoute 2) maps a front bumper 0.1-0.2 m beyond the end of a
junction's 0.27 m internal lanes onto the internal edge but on no lane; the next
``simulationStep`` segfaults when another vehicle is in the simulation. That killed the
A3C worker of the generalist-wide run twice (routes/generalist-wide.yaml, seed 21: the
episode ending at global step 807 395, on ring-r115-l1400-righthand). The poses below are
that episode's last three.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import NETWORKS, ROUTES

from sumo_rl_drive.errors import SimulationError
from sumo_rl_drive.scenario_set import load_scenario_or_set
from sumo_rl_drive.sim import bridge as bridge_module
from sumo_rl_drive.sim.bridge import (
    EGO_ID,
    JUNCTION_CLEARANCE_M,
    SumoBridge,
    clear_of_junctions,
    heading_from_sumo,
    junction_zones,
)
from sumo_rl_drive.sim.road import road_geometry
from sumo_rl_drive.sim.routes import CarPlacement, EgoPlacement, TrafficPlan

NET = NETWORKS / "ring-r115-l1400-righthand.net.xml"
EGO_LENGTH = 4.8  # [m]
# (front bumper x, y [m], SUMO angle [deg]) written in the crashing episode's last steps
CRASH_POSES = [
    (-2.3929162060124156, -114.05021883781657, 91.95879320161394),
    (-0.1087497530724506, -114.03680489624529, 90.88721303591558),  # on no lane after this
    (2.1562858266533294, -114.00584123057723, 90.11228564612198),  # this step segfaulted
]


def test_zones_sit_on_the_four_junctions_of_a_ring():
    g = road_geometry(NET)
    zones = junction_zones(g)
    # after each edge in driving order: south, east, north, west
    nodes = [(338.717, -115.0), (338.717, 115.0), (0.0, 115.0), (0.0, -115.0)]  # se ne nw sw
    assert len(zones) == 4
    for z, (nx, ny) in zip(zones, nodes, strict=True):
        assert math.hypot(z.x - nx, z.y - ny) < 0.2
        assert math.hypot(z.ux, z.uy) == pytest.approx(1.0)
        assert JUNCTION_CLEARANCE_M < z.half_length < JUNCTION_CLEARANCE_M + 0.2


def test_points_in_a_zone_go_to_its_nearer_end_and_keep_their_order():
    g = road_geometry(NET)
    zones = junction_zones(g)
    z = zones[3]  # sw: driving east (+x)
    assert (z.ux, z.uy) == pytest.approx((1.0, 0.0), abs=0.01)

    def along(p: tuple[float, float]) -> float:
        return (p[0] - z.x) * z.ux + (p[1] - z.y) * z.uy

    points = [(float(x), -114.0) for x in np.linspace(z.x - 2.0, z.x + 2.0, 401)]
    out = [clear_of_junctions(*p, zones) for p in points]
    moved = [(p, q) for p, q in zip(points, out, strict=True) if q != p]
    assert len(moved) > 100
    for p, q in moved:
        assert abs(along(p)) < z.half_length
        assert abs(along(q)) == pytest.approx(z.half_length)  # the nearer end
        assert math.copysign(1.0, along(q)) == math.copysign(1.0, along(p))
    assert all(along(a) <= along(b) + 1e-9 for a, b in zip(out, out[1:], strict=False))
    assert all(abs(q[1] - -114.0) < 0.01 for q in out)
    # far from the road and between junctions: untouched
    assert clear_of_junctions(z.x, z.y + 50.0, zones) == (z.x, z.y + 50.0)
    assert clear_of_junctions(150.0, -115.0, zones) == (150.0, -115.0)
    assert clear_of_junctions(*CRASH_POSES[1][:2], zones) != CRASH_POSES[1][:2]


def _drive_the_crash_poses(monkeypatch: pytest.MonkeyPatch, guard: bool) -> SumoBridge:
    if not guard:
        monkeypatch.setattr(bridge_module, "junction_zones", lambda geometry: [])
    sc = load_scenario_or_set(ROUTES / "generalist" / "slow-r115-l1400-right.yaml")
    g = road_geometry(sc.network_path)
    centres = [_centre(k) for k in range(len(CRASH_POSES))]
    ego_s = g.project(*centres[0][:2]).s
    plan = TrafficPlan(
        EgoPlacement(1, ego_s, 20.0),
        (CarPlacement("a.p0", 1, 50.0, 28.0),),  # one more car, on the next edge
        (20.5374, 28.2143),
    )
    bridge = SumoBridge(sc, g, EGO_LENGTH, 1.8)
    bridge.start(seed=1)
    bridge.reset(plan, *centres[0])
    bridge.step(*centres[1])  # the ego is on no lane after this step without the guard
    return bridge


def _centre(k: int, ahead_m: float = 0.0) -> tuple[float, float, float]:
    """The ego's centre and heading at CRASH_POSES[k], ``ahead_m`` further along +x."""
    fx, fy, angle = CRASH_POSES[k]
    h = heading_from_sumo(angle)
    return fx + ahead_m - EGO_LENGTH / 2 * math.cos(h), fy - EGO_LENGTH / 2 * math.sin(h), h


@pytest.mark.sumo
def test_the_crash_poses_keep_the_ego_on_a_lane(monkeypatch):
    with _drive_the_crash_poses(monkeypatch, guard=True) as bridge:
        ls = bridge._sumo
        assert ls.vehicle.getLaneID(EGO_ID) == "west_1"  # written back to the zone's start
        for k in range(20):  # the step that segfaulted, then on along the straight
            snap = bridge.step(*_centre(2, 2.3 * k))
            assert ls.vehicle.getLaneID(EGO_ID) == "south_1"
        assert set(snap.cars) == {"a.p0"}


@pytest.mark.sumo
def test_without_the_guard_the_ego_is_lost_and_the_next_step_raises(monkeypatch):
    """SUMO 1.28's defect itself: should this fail on a newer SUMO, the guard may go."""
    with _drive_the_crash_poses(monkeypatch, guard=False) as bridge:
        ls = bridge._sumo
        assert ls.vehicle.getLaneID(EGO_ID) == ""
        assert ls.vehicle.getRoadID(EGO_ID).startswith(":")  # the junction's internal edge
        with pytest.raises(SimulationError, match="lost the ego"):
            bridge.step(*_centre(2))  # stepping SUMO here would segfault
        # a new episode removes the lost ego before SUMO steps again
        plan = TrafficPlan(EgoPlacement(0, 100.0, 20.0), (), (20.5374, 28.2143))
        x, y, h = bridge.geometry.point_at(100.0, bridge.geometry.lane_centre_d(0))
        bridge.reset(plan, x, y, h)
        bridge.step(x + 2.0, y, h)
