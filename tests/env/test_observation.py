"""The observation: cars in the ego frame, and the scaled vector's layout (no SUMO).

SUMO reports a car's front bumper; with 5 m cars the centre lies 2.5 m behind it along
the car's heading. The ego's state is its centre.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_rl_drive.env import observation as ob
from sumo_rl_drive.env.observation import Surroundings, build_observation, surroundings
from sumo_rl_drive.sim.bridge import CarState
from sumo_rl_drive.vehicle.model import VehicleState

EGO_LEN = 4.8  # [m]
HALF_CAR = 2.5  # half a background car [m]


def car(cx: float, cy: float, heading: float = 0.0, speed: float = 25.0, lane: int = 0):
    """A CarState whose centre is (cx, cy): SUMO gives the front bumper."""
    return CarState(
        cx + HALF_CAR * math.cos(heading), cy + HALF_CAR * math.sin(heading), heading, speed, lane
    )


def ego(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, speed: float = 20.0, steer=0.0):
    return VehicleState(x, y, yaw, speed, steer=steer)


# ---------------------------------------------------------------------------- surroundings


def test_local_frame_centre_to_centre():
    near = surroundings(ego(), EGO_LEN, 0, {"a": car(20.0, 0.0, speed=25.0)})
    assert near.ids == ("a",)
    assert near.xy[0] == pytest.approx([20.0, 0.0])
    assert near.rel_speed[0] == pytest.approx(5.0)  # theirs - ego's
    assert near.lanes == (0,)
    assert near.leader_gap_m == pytest.approx(20.0 - (4.8 + 5.0) / 2)  # 15.1 m bumper gap


def test_bumper_offset_follows_the_cars_heading():
    """A car heading north with its front bumper at (10, 5): centre (10, 2.5)."""
    near = surroundings(ego(), EGO_LEN, 0, {"n": CarState(10.0, 5.0, math.pi / 2, 20.0, 1)})
    assert near.xy[0] == pytest.approx([10.0, 2.5])


@pytest.mark.parametrize("yaw", [math.pi / 2, math.radians(30), -2.5])
def test_local_frame_turns_with_the_ego(yaw):
    """A car 10 m ahead and 3 m to the left of a turned ego."""
    ex, ey = 100.0, -50.0
    fwd, left = (math.cos(yaw), math.sin(yaw)), (-math.sin(yaw), math.cos(yaw))
    cx, cy = ex + 10 * fwd[0] + 3 * left[0], ey + 10 * fwd[1] + 3 * left[1]
    near = surroundings(ego(ex, ey, yaw), EGO_LEN, 0, {"c": car(cx, cy, heading=yaw)})
    assert near.xy[0] == pytest.approx([10.0, 3.0], abs=1e-9)


def test_yaw_90_hand_computed():
    """Ego heading north at the origin: world +y is forward (x), world -x is left (y)."""
    near = surroundings(ego(yaw=math.pi / 2), EGO_LEN, 0, {"c": car(-4.0, 30.0, math.pi / 2)})
    assert near.xy[0] == pytest.approx([30.0, 4.0])


def test_sorted_by_distance_and_capped_at_ten():
    """Twelve cars at 120, 110, ..., 10 m, alternately ahead and behind."""
    cars = {f"c{k:02d}": car(10.0 * (12 - k) * (-1) ** k, 0.0) for k in range(12)}
    near = surroundings(ego(), EGO_LEN, 0, cars)
    assert len(near.ids) == ob.N_CARS == 10
    dist = np.hypot(near.xy[:, 0], near.xy[:, 1])
    assert list(dist) == pytest.approx([10, 20, 30, 40, 50, 60, 70, 80, 90, 100])
    assert "c00" not in near.ids and "c01" not in near.ids  # 120 m and 110 m: dropped
    assert near.ids[0] == "c11" and near.ids[-1] == "c02"
    assert near.xy[0, 0] == pytest.approx(-10.0) and near.xy[1, 0] == pytest.approx(20.0)


def test_range_is_200_m_from_the_centre():
    cars = {
        "in": car(199.9, 0.0),
        "out": car(200.1, 0.0),
        "diag_in": car(0.0, -199.0),
        "diag_out": car(150.0, 140.0),  # 205 m
    }
    near = surroundings(ego(), EGO_LEN, 0, cars)
    assert set(near.ids) == {"in", "diag_in"}


def test_empty_surroundings():
    near = surroundings(ego(), EGO_LEN, 0, {})
    assert near.ids == () and near.xy.shape == (0, 2) and near.rel_speed.shape == (0,)
    assert near.leader_gap_m == math.inf


def test_leader_gap_only_for_cars_ahead_in_the_ego_lane():
    cars = {
        "behind": car(-8.0, 0.0, lane=0),
        "other_lane_ahead": car(7.0, -3.5, lane=1),
        "ahead": car(30.0, 0.0, lane=0),
        "further": car(60.0, 0.0, lane=0),
    }
    near = surroundings(ego(), EGO_LEN, 0, cars)
    assert near.leader_gap_m == pytest.approx(30.0 - 4.9)
    # seen from the passing lane, the leader is the passing-lane car
    assert surroundings(ego(y=-3.5), EGO_LEN, 1, cars).leader_gap_m == pytest.approx(7.0 - 4.9)
    assert surroundings(ego(), EGO_LEN, 0, {"b": car(-8.0, 0.0)}).leader_gap_m == math.inf


def test_leader_gap_counts_a_leader_beyond_the_ten_nearest():
    """Ten passing-lane cars closer than the traveling-lane leader 150 m ahead."""
    cars = {f"p{k}": car(-100.0 + 20.0 * k, -3.5, lane=1) for k in range(11)}
    cars["leader"] = car(150.0, 0.0, lane=0)
    near = surroundings(ego(), EGO_LEN, 0, cars)
    assert "leader" not in near.ids
    assert near.leader_gap_m == pytest.approx(150.0 - 4.9)


# ---------------------------------------------------------------------------- vector


def test_layout_and_scaling(left_geometry):
    g = left_geometry
    # ego on the south straight at the traveling lane's centre (y = -198.25), turned 0.1 rad
    st = ego(100.0, -198.25, 0.1, 30.0, steer=0.2)
    proj = g.project(st.x, st.y)
    near = surroundings(
        st, EGO_LEN, 0, {"a": car(120.0, -198.25, speed=25.0), "b": car(90.0, -201.75, lane=1)}
    )
    obs = build_observation(g, st, proj, near)
    assert obs.shape == (ob.OBS_SIZE,) == (54,) and obs.dtype == np.float32
    assert obs[0] == pytest.approx(0.1 / ob.HEADING_SCALE, rel=1e-6)
    beta = math.atan(0.5 * math.tan(0.2))  # slip angle of the kinematic bicycle
    assert obs[1] == pytest.approx(30.0 * math.cos(beta) / 40.0, rel=1e-6)
    assert obs[2] == pytest.approx(30.0 * math.sin(beta) / 5.0, rel=1e-6)
    assert obs[3] == pytest.approx(-0.5)  # traveling lane, left-hand traffic
    rays = g.ray_distances(st.x, st.y, st.yaw, ob.RAY_ANGLES, 200.0)
    np.testing.assert_allclose(obs[4:14], rays / 200.0, rtol=1e-6)
    # the -90° ray (to the right) crosses the passing lane: 5.25 m/cos(0.1) to the edge
    assert obs[4] == pytest.approx(5.25 / math.cos(0.1) / 200.0, rel=1e-5)
    slots = obs[14:].reshape(10, 4)
    for k, vid in enumerate(near.ids):
        x, y = near.xy[k]
        expected = [1.0, x / 100.0, y / 7.0, near.rel_speed[k] / 20.0]
        np.testing.assert_allclose(slots[k], expected, rtol=1e-6, atol=1e-7)
        assert vid in ("a", "b")
    assert near.ids[0] == "b"  # 10.6 m away; "a" is 20 m away
    assert slots[1, 3] == pytest.approx((25.0 - 30.0) / 20.0)
    assert np.all(slots[2:] == 0.0)  # empty slots: presence 0 and all zero


def test_empty_slots_are_zero(left_geometry):
    g = left_geometry
    st = ego(50.0, -200.0)
    obs = build_observation(g, st, g.project(st.x, st.y), surroundings(st, EGO_LEN, 0, {}))
    assert np.all(obs[14:] == 0.0)
    assert obs[3] == pytest.approx(0.0)


def test_values_are_clipped(left_geometry):
    g = left_geometry
    st = ego(50.0, -200.0, yaw=math.pi - 0.01, speed=70.0)  # driving backwards
    near = Surroundings(
        ids=("fast", "slow"),
        xy=np.array([[300.0, 40.0], [-10.0, -50.0]]),
        rel_speed=np.array([150.0, -150.0]),
        lanes=(0, 1),
        leader_gap_m=math.inf,
    )
    obs = build_observation(g, st, g.project(st.x, st.y), near)
    assert np.all(np.abs(obs) <= ob.OBS_CLIP)
    assert obs[0] == pytest.approx(ob.OBS_CLIP)  # (π - 0.01) / 0.1 clipped to 5
    assert obs[14:18] == pytest.approx([1.0, 3.0, 5.0, 5.0])  # 40/7, 150/20 clipped to 5
    assert obs[18:22] == pytest.approx([1.0, -0.1, -5.0, -5.0])


def test_observation_lies_in_the_env_space(left_geometry):
    import gymnasium

    space = gymnasium.spaces.Box(-ob.OBS_CLIP, ob.OBS_CLIP, shape=(ob.OBS_SIZE,), dtype=np.float32)
    g = left_geometry
    rng = np.random.default_rng(0)
    for _ in range(50):
        s, d = rng.uniform(0, g.length), rng.uniform(-3, 3)
        x, y, h = g.point_at(s, d)
        st = ego(x, y, h + rng.uniform(-0.5, 0.5), rng.uniform(0, 70))
        cars = {
            f"c{k}": car(x + rng.uniform(-150, 150), y + rng.uniform(-10, 10), h, 30.0)
            for k in range(15)
        }
        obs = build_observation(g, st, g.project(x, y), surroundings(st, EGO_LEN, 0, cars))
        assert space.contains(obs)


def test_right_hand_traffic_mirrors_the_lateral_axis(right_geometry):
    """Heading error, v_y, the rays' order and car y flip; the rest is as in left-hand."""
    g = right_geometry
    x, y, h = g.point_at(300.0, g.lane_centre_d(0))
    st = ego(x, y, h + 0.05, 30.0, steer=0.1)
    c, s = math.cos(h), math.sin(h)
    cars = {"left": car(x + 20 * c - 3.5 * s, y + 20 * s + 3.5 * c, h, 35.0, lane=1)}
    proj = g.project(st.x, st.y)
    near = surroundings(st, EGO_LEN, 0, cars)
    obs = build_observation(g, st, proj, near)
    err = ob.wrap_angle(st.yaw - proj.road_heading)
    assert obs[0] == pytest.approx(-err / ob.HEADING_SCALE, rel=1e-5)
    assert obs[2] == pytest.approx(-st.v_y / ob.VY_SCALE, rel=1e-5)
    assert obs[3] == pytest.approx(-0.5, abs=1e-3)  # traveling lane: p is side-normalised
    rays = g.ray_distances(st.x, st.y, st.yaw, ob.RAY_ANGLES, 200.0)
    np.testing.assert_allclose(obs[4:14], rays[::-1] / 200.0, rtol=1e-6)
    assert near.xy[0, 1] > 2.0  # the passing-lane car is to the ego's left ...
    assert obs[16] == pytest.approx(-near.xy[0, 1] / ob.Y_SCALE, rel=1e-6)  # ... seen right


# ---------------------------------------------------------------------------- lane block


def test_the_lane_block_takes_the_nearest_car_ahead_and_behind_in_each_lane():
    half = (EGO_LEN + 2 * HALF_CAR) / 2
    xs = [30.0, 12.0, -8.0, -50.0, 3.0, 60.0]
    rel = [-2.0, -4.0, 1.0, 6.0, 10.0, 200.0]
    lanes = [0, 0, 0, 0, 1, 1]
    block = ob.lane_neighbours(xs, rel, lanes, half)
    assert len(block) == ob.LANE_NEIGHBOUR_ITEMS
    np.testing.assert_allclose(
        block,
        [
            *(1.0, (12.0 - half) / 100, -0.2),  # traveling ahead: 12 m, not 30 m
            *(1.0, (8.0 - half) / 100, 0.05),  # traveling behind: -8 m, not -50 m
            *(1.0, (3.0 - half) / 100, 0.5),  # passing ahead: alongside, a negative gap
            *(0.0, 2.0, 0.0),  # passing behind: nobody, as far as the range
        ],
    )
    assert block[7] < 0  # the car alongside overlaps the ego
    assert ob.lane_neighbours(xs[-1:], rel[-1:], lanes[-1:], half)[8] == ob.OBS_CLIP  # clipped


def test_the_mirror_image_swaps_the_lane_blocks_lanes():
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(3, ob.OBS_SIZE + 2 + ob.LANE_NEIGHBOUR_ITEMS))
    mirrored = ob.mirror_observation(obs, lane_neighbours=True)
    np.testing.assert_array_equal(mirrored[:, -12:-6], obs[:, -6:])
    np.testing.assert_array_equal(mirrored[:, -6:], obs[:, -12:-6])
    np.testing.assert_array_equal(mirrored[:, -14:-12], -obs[:, -14:-12])  # the preview
    np.testing.assert_array_equal(ob.mirror_observation(mirrored, lane_neighbours=True), obs)


def test_observation_settings_size_and_record():
    from sumo_rl_drive.a3c.config import AgentConfig
    from sumo_rl_drive.env.settings import ObservationSettings

    plain = ObservationSettings()
    assert plain.size == ob.OBS_SIZE and plain.record()["lane_neighbours"] is False
    full = ObservationSettings(None, [0, 50, 300], True)  # lists become tuples of floats
    assert full.curvature_preview_m == (0.0, 50.0, 300.0)
    assert full.size == ob.OBS_SIZE + 2 + ob.LANE_NEIGHBOUR_ITEMS
    assert full == AgentConfig(curvature_preview_m=(0, 50, 300), lane_neighbours=True).observation
    assert hash(full) == hash(ObservationSettings(None, (0.0, 50.0, 300.0), True))


# ---------------------------------------------------------------------------- other cars


def _full_observation(g, st, near, tail_before=(0.3, -0.2)):
    """The env's vector: cars, a 2-window preview stand-in, the lane block."""
    xs, ys = near.xy.T.tolist()
    rel = near.rel_speed.tolist()
    half = (EGO_LEN + 2 * HALF_CAR) / 2
    tail = [*tail_before, *ob.lane_neighbours(xs, rel, list(near.lanes), half)]
    return ob.observation_vector(g, st, g.project(st.x, st.y), xs, ys, rel, tail=tail)


@pytest.mark.parametrize("side", ["left", "right"])
def test_with_cars_rebuilds_the_slots_and_the_lane_block_as_the_env(side, request):
    g = request.getfixturevalue(f"{side}_geometry")
    rng = np.random.default_rng(1)
    x, y, h = g.point_at(400.0, g.lane_centre_d(0))
    st = ego(x, y, h + 0.02, 30.0)
    cars = {
        f"c{k}": car(x + rng.uniform(-150, 150), y + rng.uniform(-5, 5), h, 30.0, k % 2)
        for k in range(14)
    }
    near = surroundings(st, EGO_LEN, 0, cars)
    obs = _full_observation(g, st, near)
    half = (EGO_LEN + 2 * HALF_CAR) / 2
    np.testing.assert_array_equal(ob.with_cars(obs, near, g.lefthand, True, half), obs)
    # the traveling lane's cars alone: as the env would see them (the ten kept, nearest first)
    mine = [i for i, lane in enumerate(near.lanes) if lane == 0]
    fewer = Surroundings(
        tuple(near.ids[i] for i in mine), near.xy[mine], near.rel_speed[mine],
        tuple(near.lanes[i] for i in mine), near.leader_gap_m,
    )  # fmt: skip
    rebuilt = ob.with_cars(obs, fewer, g.lefthand, True, half)
    np.testing.assert_array_equal(rebuilt, _full_observation(g, st, fewer))
    assert not np.array_equal(rebuilt, obs)
    # moved cars are sorted again and dropped beyond the range
    moved = near._replace(xy=near.xy * np.array([[3.0, 1.0]]))
    kept = [i for i in np.argsort(np.hypot(*moved.xy.T)) if np.hypot(*moved.xy[i]) <= 200]
    sorted_moved = Surroundings(
        tuple(near.ids[i] for i in kept), moved.xy[kept], near.rel_speed[kept],
        tuple(near.lanes[i] for i in kept), near.leader_gap_m,
    )  # fmt: skip
    assert len(kept) < len(near.ids)
    np.testing.assert_array_equal(
        ob.with_cars(obs, moved, g.lefthand, True, half), _full_observation(g, st, sorted_moved)
    )
