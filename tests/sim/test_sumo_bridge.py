"""SumoBridge on a real libsumo: placement, circulating ring traffic, reaction to the ego.

libsumo runs one simulation per process: every test closes its bridge (context manager).
The ego is driven by the test along a lane centre with ``RoadGeometry.point_at``.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sumo_rl_drive.errors import SimulationError
from sumo_rl_drive.scenario import scenario_from_dict
from sumo_rl_drive.sim.bridge import EGO_ID, SumoBridge, heading_from_sumo, sumo_angle
from sumo_rl_drive.sim.routes import plan_traffic

pytestmark = pytest.mark.sumo

DT = 0.1  # [s]


def test_sumo_angle_round_trip():
    assert sumo_angle(0.0) == pytest.approx(90.0)  # east
    assert sumo_angle(math.pi / 2) == pytest.approx(0.0)  # north
    assert sumo_angle(-math.pi / 2) == pytest.approx(180.0)
    for h in (-3.0, -1.0, 0.0, 0.5, 2.0, 3.1):
        back = heading_from_sumo(sumo_angle(h))
        assert math.cos(back - h) == pytest.approx(1.0)


def scenario(highway_dict, ego_lane: str, speed_kmh: float, position_m: float = 60.0, **traffic):
    raw = copy.deepcopy(highway_dict)
    raw["ego"]["start"] = {"lane": ego_lane, "position_m": position_m, "speed_kmh": speed_kmh}
    for lane, density in traffic.items():
        raw["traffic"][lane]["density_per_km"] = density
    raw["episode"]["length_s"] = 400
    return scenario_from_dict(raw)


class LaneDriver:
    """Moves the ego along a lane centre at a constant speed."""

    def __init__(self, geometry, plan):
        self.g, self.s, self.v = geometry, plan.ego.s, plan.ego.speed
        self.d = geometry.lane_centre_d(plan.ego.lane)

    def pose(self) -> tuple[float, float, float]:
        return self.g.point_at(self.s, self.d)

    def advance(self) -> tuple[float, float, float]:
        self.s += self.v * DT
        return self.pose()


def test_reset_places_every_car_where_planned(highway_dict, left_geometry):
    sc = scenario(highway_dict, "passing", 130.0, traveling=12, passing=5)
    g = left_geometry
    plan = plan_traffic(sc, g, np.random.default_rng(3), tag="a")
    assert len(plan.cars) == round(12 * g.length / 1000) + round(5 * g.length / 1000)
    with SumoBridge(sc, g, 4.8, 1.8) as bridge:
        bridge.start(seed=1)
        drv = LaneDriver(g, plan)
        snap = bridge.reset(plan, *drv.pose())
        assert bridge.vehicle_count() == len(plan.cars) + 1
        cars = bridge.all_cars()
        assert EGO_ID not in cars and set(cars) == {c.vehicle_id for c in plan.cars}
        for c in plan.cars:
            st = cars[c.vehicle_id]
            p = g.project(st.x, st.y)
            assert st.lane == c.lane
            assert g.lane_offset(p.d) == pytest.approx(-0.5 if c.lane == 0 else 0.5, abs=0.01)
            # one step after insertion: the front bumper moved v·dt from its planned s
            assert g.ring_delta(c.s, p.s) == pytest.approx(c.speed * DT, abs=0.1)
        # the snapshot holds the cars within 200 m of the ego, the ego excluded
        ex, ey, _ = drv.pose()
        within = {v for v, st in cars.items() if math.hypot(st.x - ex, st.y - ey) < 195}
        assert within <= set(snap.cars) and EGO_ID not in snap.cars
        assert not snap.sumo_collision


def test_ring_traffic_circulates_for_300_s(highway_dict, left_geometry):
    """Cars keep circulating with no loss; traveling 90 km/h, passing 130 km/h; no lane
    changes. The ego drives the passing lane at 130 km/h. Only the car right behind it
    drives slower: SUMO's followers keep the gap they need should the ego brake at its
    vType decel (10 m/s²): 116 m at 130 km/h, more than the 63 m it starts with."""
    sc = scenario(highway_dict, "passing", 130.0, traveling=16, passing=8)
    g = left_geometry
    plan = plan_traffic(sc, g, np.random.default_rng(0), tag="c")
    planned_lane = {c.vehicle_id: c.lane for c in plan.cars}
    follower = max(
        (c for c in plan.cars if c.lane == 1),
        key=lambda c: g.ring_delta(plan.ego.s, c.s) % g.length,
    ).vehicle_id
    with SumoBridge(sc, g, 4.8, 1.8) as bridge:
        bridge.start(seed=2)
        drv = LaneDriver(g, plan)
        bridge.reset(plan, *drv.pose())
        n = bridge.vehicle_count()
        assert n == len(plan.cars) + 1 == 28 + 14 + 1
        t0 = None
        for k in range(3000):  # 300 s
            snap = bridge.step(*drv.advance())
            t0 = snap.time if t0 is None else t0
            assert not snap.sumo_collision
            if k % 250 == 249:
                assert bridge.vehicle_count() == n
                cars = bridge.all_cars()
                assert {v: c.lane for v, c in cars.items()} == planned_lane
                for vid, c in cars.items():
                    want = 90.0 if c.lane == 0 else 130.0
                    if vid == follower:
                        assert 100.0 < c.speed * 3.6 < want + 0.01
                    else:
                        assert c.speed * 3.6 == pytest.approx(want, abs=0.01), vid
        assert snap.time - t0 == pytest.approx(299.9, abs=1e-6)


def test_a_car_behind_a_slow_ego_brakes(highway_dict, left_geometry):
    """The ego crawls at 50 km/h in the traveling lane; the 90 km/h car behind it closes
    in and has to brake to the ego's speed, without hitting it."""
    sc = scenario(highway_dict, "traveling", 50.0, traveling=10, passing=0)
    g = left_geometry
    plan = plan_traffic(sc, g, np.random.default_rng(0), tag="b")
    behind = max(
        (c for c in plan.cars if c.lane == 0),
        key=lambda c: g.ring_delta(plan.ego.s, c.s) % g.length,  # last car before the ego
    )
    ahead = min(
        (c for c in plan.cars if c.lane == 0),
        key=lambda c: g.ring_delta(plan.ego.s, c.s) % g.length,  # first car after the ego
    )
    with SumoBridge(sc, g, 4.8, 1.8) as bridge:
        bridge.start(seed=3)
        drv = LaneDriver(g, plan)
        bridge.reset(plan, *drv.pose())
        speeds, gaps = [], []
        for _ in range(300):  # 30 s
            snap = bridge.step(*drv.advance())
            assert not snap.sumo_collision
            car = snap.cars[behind.vehicle_id]
            speeds.append(car.speed)
            gaps.append(g.ring_delta(g.project(car.x, car.y).s, drv.s) - 4.8 / 2)
        assert min(speeds) * 3.6 < 55.0  # it slowed from 90 to about the ego's 50 km/h
        assert speeds[-1] * 3.6 == pytest.approx(50.0, abs=2.0)
        assert min(gaps) > 1.0  # bumper gap to the ego stayed open
        # the car ahead of the ego was not held up
        assert bridge.all_cars()[ahead.vehicle_id].speed * 3.6 == pytest.approx(90.0, abs=0.01)


def test_step_before_start_and_after_close(highway_dict, left_geometry):
    sc = scenario(highway_dict, "traveling", 90.0)
    bridge = SumoBridge(sc, left_geometry, 4.8, 1.8)
    with pytest.raises(SimulationError, match="not running"):
        bridge.step(0.0, -200.0, 0.0)
    bridge.start(seed=0)
    assert bridge.running
    bridge.close()
    bridge.close()  # twice is fine
    assert not bridge.running
    with pytest.raises(SimulationError, match="not running"):
        bridge.vehicle_count()


def test_a_second_bridge_takes_over_this_process_sumo(highway_dict, left_geometry):
    """libsumo runs one simulation per process: starting a second bridge closes the first,
    which must start again before it is used."""
    sc = scenario(highway_dict, "traveling", 90.0, traveling=5, passing=2)
    g = left_geometry
    plan = plan_traffic(sc, g, np.random.default_rng(0), tag="x")
    first, second = SumoBridge(sc, g, 4.8, 1.8), SumoBridge(sc, g, 4.8, 1.8)
    try:
        first.start(seed=0)
        second.start(seed=0)
        assert second.running and not first.running
        with pytest.raises(SimulationError, match="not running"):
            first.step(0.0, -200.0, 0.0)
        drv = LaneDriver(g, plan)
        second.reset(plan, *drv.pose())
        assert second.vehicle_count() == len(plan.cars) + 1
    finally:
        first.close()
        second.close()
