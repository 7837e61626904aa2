"""The env on a scenario set and on lane-speed ranges, in SUMO: members drawn per episode,
SUMO restarted only for a new network, each episode's lane speeds in SUMO."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from helpers import ROOT

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.sim.bridge import SumoBridge
from sumo_rl_drive.sim.road import road_geometry
from sumo_rl_drive.units import KMH_PER_MS

pytestmark = pytest.mark.sumo

NETWORKS = ROOT / "networks"


def member(name: str, net: str, traveling_kmh: Any = 90, length_s: float = 3.0) -> dict[str, Any]:
    side = "left" if "lefthand" in net else "right"
    return {
        "name": name,
        "network": {"file": str(NETWORKS / f"{net}.net.xml"), "driving_side": side},
        "traffic": {
            "traveling": {"speed_kmh": traveling_kmh, "density_per_km": 12},
            "passing": {"speed_kmh": 130, "density_per_km": 5},
        },
        "ego": {"start": {"lane": "traveling", "speed_kmh": 90}},
        "episode": {"length_s": length_s},
    }


def write_set(tmp: Path, members: list[dict[str, Any]]) -> Path:
    for m in members:
        (tmp / f"{m['name']}.yaml").write_text(yaml.safe_dump(m), encoding="utf-8")
    raw = {"name": "mixed", "members": [f"{m['name']}.yaml" for m in members]}
    path = tmp / "set.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return path


def run_episode(env: HighwayCruiseEnv) -> int:
    steps, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
        steps, done = steps + 1, term or trunc
    return steps


def test_members_are_drawn_per_episode_and_sumo_restarts_only_for_a_new_network(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_set(
        tmp_path,
        [
            member("left-a", "ring-r200-lefthand", length_s=3.0),
            member("left-b", "ring-r200-lefthand", traveling_kmh=80, length_s=2.0),
            member("tight-right", "ring-r120-l1500-righthand", length_s=1.0),
        ],
    )
    starts: list[Path] = []
    real_start = SumoBridge.start

    def counting_start(bridge: SumoBridge, seed: int) -> None:
        starts.append(bridge.scenario.network_path)
        real_start(bridge, seed)

    monkeypatch.setattr(SumoBridge, "start", counting_start)
    env = HighwayCruiseEnv(path, action_frame="road")
    seen: list[str] = []
    try:
        env.reset(seed=11)
        for k in range(12):
            sc = env.scenario
            seen.append(sc.name)
            assert env.geometry is road_geometry(sc.network_path)
            assert env.geometry.lefthand == (sc.network.driving_side == "left")
            assert run_episode(env) == sc.episode.max_steps  # zero actions follow the lane
            if k < 11:
                env.reset()
    finally:
        env.close()
    assert set(seen) == {"left-a", "left-b", "tight-right"}
    network_changes = sum(
        1 for a, b in zip([seen[0], *seen], seen, strict=False) if ("tight" in a) != ("tight" in b)
    )
    # the first start, plus one per change of network (not per change of member)
    assert len(starts) == 1 + network_changes < 1 + len(seen)


def test_the_same_seed_gives_the_same_members_and_episodes(tmp_path: Path) -> None:
    path = write_set(
        tmp_path,
        [member("a", "ring-r200-lefthand", length_s=1.0), member("b", "ring-r200-righthand", 1.0)],
    )

    def rollout() -> list[tuple[str, float]]:
        env = HighwayCruiseEnv(path)
        out = []
        try:
            env.reset(seed=4)
            for _ in range(6):
                out.append((env.scenario.name, round(env.ego.state.x, 9)))
                run_episode(env)
                env.reset()
        finally:
            env.close()
        return out

    assert rollout() == rollout()


def test_each_episode_drives_its_drawn_lane_speed(tmp_path: Path) -> None:
    path = tmp_path / "ranged.yaml"
    raw = member("ranged", "ring-r200-lefthand", traveling_kmh=[60, 100], length_s=2.0)
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    env = HighwayCruiseEnv(path)
    drawn = []
    try:
        env.reset(seed=2)
        for _ in range(3):
            assert env.plan is not None
            speed = env.plan.lane_speeds[0]
            drawn.append(speed)
            run_episode(env)
            cars = env.bridge.all_cars()
            traveling = [c.speed for c in cars.values() if c.lane == 0]
            assert traveling, "no traveling-lane car"
            # free-flowing cars cruise at the episode's speed (SUMO rounds to 4 decimals)
            assert max(traveling) == pytest.approx(speed, abs=1e-3)
            env.reset()
    finally:
        env.close()
    assert len(set(drawn)) == 3
    assert all(60 / KMH_PER_MS <= v <= 100 / KMH_PER_MS for v in drawn)
