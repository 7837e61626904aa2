"""Scenario sets and lane-speed ranges: loading, their errors, the per-episode draws."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from helpers import ROOT, ROUTES

from sumo_rl_drive.cli import main
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.scenario import load_scenario, scenario_from_dict
from sumo_rl_drive.scenario_set import ScenarioSet, as_set, load_scenario_or_set
from sumo_rl_drive.sim.road import road_geometry
from sumo_rl_drive.sim.routes import plan_traffic
from sumo_rl_drive.units import KMH_PER_MS

NETWORKS = ROOT / "networks"


def member(name: str, net: str = "ring-r200-lefthand", **over: Any) -> dict[str, Any]:
    """A scenario mapping on one of the shipped networks (absolute path)."""
    side = "left" if "lefthand" in net else "right"
    raw: dict[str, Any] = {
        "name": name,
        "network": {"file": str(NETWORKS / f"{net}.net.xml"), "driving_side": side},
        "traffic": {
            "traveling": {"speed_kmh": 90, "density_per_km": 10},
            "passing": {"speed_kmh": 130, "density_per_km": 5},
        },
        "episode": {"length_s": 20},
    }
    raw.update(over)
    return raw


def write(path: Path, raw: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture
def two_members(tmp_path: Path) -> Path:
    write(tmp_path / "a.yaml", member("a"))
    write(tmp_path / "b.yaml", member("b", "ring-r120-l1500-righthand"))
    return write(
        tmp_path / "set.yaml",
        {"name": "both", "members": [{"file": "a.yaml", "weight": 3}, "b.yaml"], "seed": 7},
    )


# ---------------------------------------------------------------- loading
def test_a_set_file_loads_its_members_and_weights(two_members: Path) -> None:
    s = load_scenario_or_set(two_members)
    assert isinstance(s, ScenarioSet)
    assert [m.name for m in s.members] == ["a", "b"]
    assert s.weights == (3.0, 1.0) and s.seed == 7
    assert s.probabilities.tolist() == [0.75, 0.25]
    assert s.members[1].network.driving_side == "right"
    lines = s.describe()
    assert lines[0].startswith(" 75.0%  a: left-hand on ring-r200-lefthand.net.xml, traveling 90")


def test_a_scenario_file_loads_as_a_scenario_and_wraps_as_a_set_of_one() -> None:
    sc = load_scenario_or_set(ROUTES / "highway.yaml")
    assert not isinstance(sc, ScenarioSet)
    one = as_set(sc)
    assert one.members == (sc,) and one.seed == sc.seed and one.name == sc.name


@pytest.mark.parametrize(("name", "size"), [("generalist", 10), ("generalist-wide", 16)])
def test_the_shipped_training_sets_and_validation_grid_load(name: str, size: int) -> None:
    s = load_scenario_or_set(ROUTES / f"{name}.yaml")
    assert isinstance(s, ScenarioSet) and len(s.members) == size
    grid = sorted((ROUTES / "validation").glob("*.yaml"))
    assert len(grid) >= 12
    cells = [load_scenario(p) for p in grid]
    sides = {c.network.driving_side for c in cells}
    assert sides == {"left", "right"}
    # the paper's ring is in both (the shipped scenarios drive it); no other ring is
    paper = {NETWORKS / f"ring-r200-{side}hand.net.xml" for side in ("left", "right")}
    shared = {m.network_path for m in s.members} & {c.network_path for c in cells}
    assert shared <= paper, f"validation rings trained on: {sorted(shared - paper)}"


@pytest.mark.parametrize(
    ("entries", "expected"),
    [
        ([], "members: List should have at least 1 item"),
        (["missing.yaml"], "members[0]: "),
        ([{"file": "a.yaml", "weight": 0}], "members.0"),
        ([{"file": "a.yaml", "colour": "red"}], "colour"),
        (["a.yaml", "a-again.yaml"], "scenario names must differ (given twice: ['a'])"),
        (["a.yaml", "other-reward.yaml"], "differ in reward"),
        (["a.yaml", "other-step.yaml"], "differ in episode.step_length_s"),
        (["a.yaml", "nested.yaml"], "is a set file (sets do not nest)"),
    ],
)
def test_bad_set_files_are_one_line_errors(
    tmp_path: Path, entries: list[Any], expected: str
) -> None:
    write(tmp_path / "a.yaml", member("a"))
    write(tmp_path / "a-again.yaml", member("a"))
    write(tmp_path / "other-reward.yaml", member("c", reward="highway-edge-margin"))
    write(tmp_path / "other-step.yaml", member("d", episode={"length_s": 20, "step_length_s": 0.2}))
    write(tmp_path / "nested.yaml", {"name": "inner", "members": ["a.yaml"]})
    path = write(tmp_path / "set.yaml", {"name": "s", "members": entries})
    with pytest.raises(ConfigError) as exc:
        load_scenario_or_set(path)
    message = str(exc.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    assert expected in message


def test_commands_that_take_one_scenario_refuse_a_set(
    two_members: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ConfigError, match="a scenario set .*one scenario file"):
        load_scenario(two_members)
    assert main(["scenario", "build", str(two_members), "--out", str(tmp_path / "b")]) == 2
    assert "a scenario set" in capsys.readouterr().err


def test_scenario_check_prints_the_distribution(
    two_members: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["scenario", "check", str(two_members)]) == 0
    out = capsys.readouterr().out.splitlines()
    head = "ok (set both: 2 members, one drawn per episode, reward highway-paper)"
    assert out[0] == f"{two_members}: {head}"
    assert out[1].startswith("   75.0%  a: ") and out[2].startswith("   25.0%  b: ")


# ---------------------------------------------------------------- draws
def test_draws_follow_the_weights_and_a_set_of_one_draws_nothing(two_members: Path) -> None:
    s = load_scenario_or_set(two_members)
    assert isinstance(s, ScenarioSet)
    rng = np.random.default_rng(0)
    names = [s.draw(rng).name for _ in range(4000)]
    assert 0.72 < names.count("a") / len(names) < 0.78
    one, rng = as_set(s.members[0]), np.random.default_rng(1)
    before = rng.bit_generator.state
    assert one.draw(rng) is s.members[0]
    assert rng.bit_generator.state == before


def test_lane_speed_ranges_are_drawn_per_episode_and_bound_the_density() -> None:
    raw = member("ranged")
    raw["traffic"]["traveling"] = {"speed_kmh": [60, 80], "density_per_km": [0, 30]}
    sc = scenario_from_dict(raw)
    assert sc.traffic.traveling.speed_range == (60.0, 80.0)
    geometry = road_geometry(sc.network_path)
    rng = np.random.default_rng(3)
    speeds = {plan_traffic(sc, geometry, rng, tag="e").lane_speeds for _ in range(20)}
    assert len({trav for trav, _ in speeds}) == 20  # a new speed each episode
    assert all(60 / KMH_PER_MS <= trav <= 80 / KMH_PER_MS for trav, _ in speeds)
    assert {pas for _, pas in speeds} == {130 / KMH_PER_MS}  # a fixed speed stays
    raw["traffic"]["traveling"]["density_per_km"] = 34  # fits at 60 km/h, not at 80
    with pytest.raises(ConfigError, match="more cars than fit at 80 km/h"):
        scenario_from_dict(raw)


def test_fixed_lane_speeds_draw_nothing_from_the_episode_rng() -> None:
    sc = load_scenario(ROUTES / "highway.yaml")
    geometry = road_geometry(sc.network_path)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    plan_traffic(sc, geometry, a, tag="e")
    # the placement alone: ego lane/start/speed, then per lane the density and the phase
    b.uniform(0, geometry.length)
    b.uniform(80, 110)
    b.uniform(8, 16)
    b.uniform(3, 8)
    b.uniform(0, 1)  # the passing lane's phase (the ego's lane is phased on the ego)
    assert a.bit_generator.state == b.bit_generator.state


@pytest.mark.parametrize("bad", [[80, 60], [0, 50], [100, 250], -5])
def test_bad_lane_speeds_are_refused(bad: Any) -> None:
    raw = member("bad")
    raw["traffic"]["passing"]["speed_kmh"] = bad
    with pytest.raises(ConfigError, match=r"traffic\.passing\.speed_kmh"):
        scenario_from_dict(raw)
