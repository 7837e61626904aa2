"""The shipped policy loads with the safe loader and acts on a real observation shape."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ROOT

from sumo_rl_drive.a3c.checkpoint import load_policy
from sumo_rl_drive.env.observation import OBS_SIZE
from sumo_rl_drive.policies.trained import policy_env

SHIPPED = ROOT / "agents" / "highway-a3c.pt"
V1 = ROOT / "agents" / "highway-a3c-v1.pt"  # shipped until session 14


def test_shipped_policies_load_and_act_deterministically() -> None:
    actor, ckpt = load_policy(SHIPPED)  # the generalist: distilled, lane-choice, lane block
    assert ckpt.action_frame == "lane-choice" and ckpt.agent.lane_neighbours
    assert (ckpt.obs_size, ckpt.action_size) == (ckpt.agent.observation.size, 2)
    assert ckpt.payload["distilled"]["config"]["teacher"] == "cruise"
    old, v1 = load_policy(V1)
    assert (v1.obs_size, v1.action_size) == (OBS_SIZE, 2)
    assert v1.progress.global_step > 1_000_000
    for policy, size in ((actor, ckpt.obs_size), (old, OBS_SIZE)):
        obs = np.zeros(size, dtype=np.float32)
        a1, a2 = policy.act(obs), policy.act(obs)
        assert a1.shape == (2,) and np.all(np.abs(a1) <= 1.0)
        np.testing.assert_array_equal(a1, a2)  # the mean action: deterministic


@pytest.mark.sumo
@pytest.mark.parametrize("route", ["highway.yaml", "highway-righthand.yaml"])
def test_shipped_policy_drives_the_first_30_s_of_an_evaluation_episode(route: str) -> None:
    """Seed 1000 is evaluation episode 0 of the README table (a full 200 s there): the
    first 30 s stay on the road, collision-free, mostly in the passing lane above
    100 km/h. Fails if the env's observation or action semantics drift from the ones the
    policy was trained with; on the right-hand ring it fails without the driving-side
    mirroring of observation and action (the lane block, the lane frame)."""

    actor, ckpt = load_policy(SHIPPED)
    env = policy_env(ckpt, ROOT / "routes" / route)
    try:
        obs, _ = env.reset(seed=1000)
        speeds, lanes = [], []
        for _ in range(300):
            obs, _, terminated, truncated, info = env.step(actor.act(obs))
            assert not (terminated or truncated), info
            speeds.append(info["speed_kmh"])
            lanes.append(info["lane_index"])
    finally:
        env.close()
    assert np.mean(speeds[50:]) > 100.0
    assert np.mean(lanes) > 0.5  # the passing lane is lane 1


@pytest.mark.sumo
def test_shipped_policy_waits_for_the_car_closing_at_the_risky_starts() -> None:
    """Seeds 2010, 2043, 2057, 2069 and 2094 (validation starts) put a 130 km/h car just
    behind in the passing lane; the A3C policy that agents/highway-a3c-v1.pt was
    distilled from moves over in front of it and is hit within 3 s in all five."""
    actor, ckpt = load_policy(SHIPPED)
    env = policy_env(ckpt, ROOT / "routes" / "highway.yaml")
    try:
        for seed in (2010, 2043, 2057, 2069, 2094):
            obs, _ = env.reset(seed=seed)
            for _ in range(30):
                obs, _, terminated, _, info = env.step(actor.act(obs))
                assert not terminated, (seed, info)
    finally:
        env.close()


CIRCUIT = ROOT / "agents" / "circuit-a3c.pt"


@pytest.mark.sumo
def test_the_circuit_policy_laps_the_held_out_course() -> None:
    """The first 150 s of the held-out course's evaluation (agents/circuit-a3c/: 300 s,
    best lap 105.1 s): on the track throughout, past the 50 m arc after the sweeper
    where every student without the curvature preview, and the students of the racing
    line on its full band, slid off, one lap done. Fails if
    the preview's values or the observation's layout drift from those it learnt on."""
    actor, ckpt = load_policy(CIRCUIT)
    edges = ckpt.agent.curvature_preview_m
    assert edges is not None and ckpt.obs_size == OBS_SIZE + len(edges) - 1
    env = policy_env(ckpt, ROOT / "routes" / "circuits" / "test-course.yaml")
    g = env.geometry
    s_table, k_table = g.curvature_table()
    inside: list[float] = []  # the offset toward the inside where the road bends hardest
    try:
        obs, _ = env.reset(seed=1)
        travelled = 0.0
        for _ in range(1500):
            obs, _, terminated, truncated, info = env.step(actor.act(obs))
            assert not (terminated or truncated), info
            travelled += info["speed_kmh"] / 3.6 * env.dt
            proj = g.project(env.ego.state.x, env.ego.state.y)
            k = float(np.interp(proj.s, s_table, k_table, period=g.length))
            if abs(k) > 1 / 20:  # the 15 m hairpin (no other curve is under 40 m)
                inside.append(math.copysign(proj.d, k))
    finally:
        env.close()
    assert travelled > g.length  # more than a lap in 150 s
    assert inside and max(inside) > 1.0  # takes the hairpin's inside (apex +2.16 m)


@pytest.mark.sumo
def test_the_generalist_drives_a_validation_cell_where_v1_crashed() -> None:
    """v13 (an empty traveling lane beside 120 km/h traffic, a 3 km ring with 280 m
    curves): agents/highway-a3c-v1.pt crashed in 9 of its 10 grid episodes; the
    generalist drives the first 60 s of episode 0 clean, faster than 100 km/h."""
    actor, ckpt = load_policy(SHIPPED)
    env = policy_env(ckpt, ROOT / "routes" / "validation" / "v13-empty-traveling.yaml")
    try:
        obs, _ = env.reset(seed=1000)
        speeds = []
        for _ in range(600):
            obs, _, terminated, truncated, info = env.step(actor.act(obs))
            assert not (terminated or truncated), info
            speeds.append(info["speed_kmh"])
    finally:
        env.close()
    assert np.mean(speeds[100:]) > 100.0
