"""The keep-lane driver stays on the road and centred in its lane on the real ring."""

from __future__ import annotations

from pathlib import Path

import pytest

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.policies.keep_lane import LaneKeepingDriver
from sumo_rl_drive.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.sumo
@pytest.mark.parametrize("route", ["highway.yaml", "highway-righthand.yaml"])
def test_keep_lane_driver_stays_in_the_traveling_lane_through_the_curves(route: str) -> None:
    sc = load_scenario(ROOT / "routes" / route)
    sc = sc.model_copy(update={"episode": sc.episode.model_copy(update={"length_s": 60.0})})
    env = HighwayCruiseEnv(sc)
    driver = LaneKeepingDriver(lane=0)
    try:
        for seed in (1003, 1005, 1008):  # seeds whose starts once drifted off the road
            env.reset(seed=seed)
            offsets = []
            while True:
                _, _, terminated, truncated, info = env.step(driver.act(env))
                offsets.append(info["lane_offset"])
                if terminated or truncated:
                    break
            assert truncated and not terminated, f"seed {seed} ended early: {info}"
            assert all(info_p < 0 for info_p in offsets)  # never left the traveling lane
            assert max(abs(p + 0.5) for p in offsets) < 0.25  # within 0.9 m of its centre
            # and centred on it: reading the lateral speed off the heading alone, the car
            # rode 0.25-0.3 m (0.07-0.09 lane widths) off the centre through the curves
            assert abs(sum(offsets) / len(offsets) + 0.5) < 0.03
    finally:
        env.close()
