"""Scenario files: the shipped ones load; every bad input is a one-line ConfigError that
names the file, the field and what is allowed. Also ``scenario check`` / ``scenario build``.
"""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml
from helpers import LEFT_NET, RIGHT_NET, ROOT, ROUTES

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.scenario import LaneTraffic, Scenario, load_scenario, scenario_from_dict

SHIPPED = sorted(
    p for p in ROUTES.glob("*.yaml") if p.stem not in ("generalist", "generalist-wide", "circuits")
)  # sets


def write(tmp_path: Path, raw: Any, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(raw if isinstance(raw, str) else yaml.safe_dump(raw), encoding="utf-8")
    return path


def config_error(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert msg.startswith(str(path)), msg
    return msg


# ---------------------------------------------------------------------------- shipped


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_scenarios_load(path):
    sc = load_scenario(path)
    assert isinstance(sc, Scenario)
    assert sc.name == path.stem
    assert sc.network_path.is_file()
    assert sc.network_path.parent == ROOT / "networks"
    assert sc.reward_spec().name == "highway-paper"
    t = sc.traffic
    assert (t.traveling.speed_kmh, t.passing.speed_kmh) == (90, 130)
    for lane in (t.traveling, t.passing):
        lo, hi = lane.density_range
        assert 0 <= lo <= hi <= lane.max_density_per_km
    training_only = path.stem == "highway-curriculum"  # 30 s episodes, by design
    assert sc.episode.max_steps == (300 if training_only else 2000)


def test_at_least_the_four_shipped_scenarios():
    assert {p.stem for p in SHIPPED} >= {
        "highway",
        "highway-dense",
        "highway-sparse",
        "highway-righthand",
    }


def test_max_density_hand_computed():
    """1000 / (5 m car + 2.5 m min gap + 1 s · v): 90 km/h → 1000/32.5 = 30.77 cars/km."""
    assert LaneTraffic(speed_kmh=90, density_per_km=1).max_density_per_km == pytest.approx(
        1000 / 32.5
    )
    assert LaneTraffic(speed_kmh=130, density_per_km=1).max_density_per_km == pytest.approx(
        1000 / (7.5 + 130 / 3.6)
    )


def test_density_at_the_limit_is_accepted(highway_dict):
    highway_dict["traffic"]["traveling"]["density_per_km"] = 30.7
    sc = scenario_from_dict(highway_dict)
    assert sc.traffic.traveling.density_range == (30.7, 30.7)


# ---------------------------------------------------------------------------- bad fields


def _set(path: str, value: Any):
    def mutate(d: dict[str, Any]) -> None:
        *parents, key = path.split(".")
        for p in parents:
            d = d[p]
        d[key] = value

    return mutate


def _drop(path: str):
    def mutate(d: dict[str, Any]) -> None:
        *parents, key = path.split(".")
        for p in parents:
            d = d[p]
        del d[key]

    return mutate


BAD = [
    # (id, mutation, substrings the message must contain: the field and what is allowed)
    ("missing-name", _drop("name"), ["name: missing field"]),
    ("missing-traffic", _drop("traffic"), ["traffic: missing field"]),
    ("missing-lane", _drop("traffic.passing"), ["traffic.passing: missing field"]),
    ("missing-density", _drop("traffic.traveling.density_per_km"), ["density_per_km: missing"]),
    (
        "unknown-top",
        _set("colour", "red"),
        ["colour: unknown field", "allowed: name, network, traffic, ego, episode, reward, seed"],
    ),
    (
        "unknown-nested",
        _set("traffic.traveling.sped_kmh", 90),
        ["traffic.traveling.sped_kmh: unknown field", "allowed: speed_kmh, density_per_km"],
    ),
    (
        "unknown-ego-start",
        _set("ego.start.lanes", "traveling"),
        ["ego.start.lanes: unknown field", "lane, position_m, speed_kmh"],
    ),
    ("unknown-source", _set("source", "x.yaml"), ["source: unknown field", "allowed:"]),
    (
        "type-speed",
        _set("traffic.traveling.speed_kmh", "fast"),
        ["traffic.traveling.speed_kmh:", "expected a number", "'fast'"],
    ),
    (
        "type-density",
        _set("traffic.traveling.density_per_km", "many"),
        ["traffic.traveling.density_per_km: expected a number >= 0", "[low, high]", "'many'"],
    ),
    (
        "type-density-triple",
        _set("traffic.passing.density_per_km", [1, 2, 3]),
        ["traffic.passing.density_per_km: expected", "[low, high] pair", "[1, 2, 3]"],
    ),
    (
        "type-traffic",
        _set("traffic", [1, 2]),
        ["traffic: expected a mapping"],
    ),
    ("type-seed", _set("seed", 1.5), ["seed:", "integer"]),
    (
        "type-reward",
        _set("reward", 3),
        ["reward: expected a preset name or an inline spec mapping", "(got 3)"],
    ),
    (
        "type-ego-speed",
        _set("ego.start.speed_kmh", "quick"),
        ["ego.start.speed_kmh: expected a number in [0, 200]", "'random'", "'quick'"],
    ),
    (
        "type-position",
        _set("ego.start.position_m", "here"),
        ["ego.start.position_m: expected a number >= 0", "'random'"],
    ),
    ("enum-lane", _set("ego.start.lane", "left"), ["ego.start.lane:", "'traveling'", "'passing'"]),
    ("enum-side", _set("network.driving_side", "middle"), ["driving_side:", "'left' or 'right'"]),
    (
        "negative-density",
        _set("traffic.traveling.density_per_km", -1),
        ["traffic.traveling.density_per_km: must be >= 0", "got -1"],
    ),
    (
        "negative-density-range",
        _set("traffic.passing.density_per_km", [-2, 3]),
        ["traffic.passing.density_per_km: must be >= 0", "low <= high"],
    ),
    (
        "range-low-above-high",
        _set("traffic.traveling.density_per_km", [16, 8]),
        ["traffic.traveling.density_per_km:", "low <= high", "[16.0, 8.0]"],
    ),
    (
        "speed-range-low-above-high",
        _set("ego.start.speed_kmh", [110, 80]),
        ["ego.start.speed_kmh:", "low <= high"],
    ),
    (
        "nan-density",
        _set("traffic.traveling.density_per_km", float("nan")),
        ["traffic.traveling.density_per_km: expected a number"],
    ),
    ("nan-length", _set("episode.length_s", float("inf")), ["episode.length_s:", "finite"]),
    (
        "impossible-density",
        _set("traffic.traveling.density_per_km", 40),
        ["traffic.traveling:", "density_per_km 40", "allowed up to 30.8"],
    ),
    (
        "impossible-density-range",
        _set("traffic.passing.density_per_km", [10, 25]),
        ["traffic.passing:", "130 km/h", "allowed up to 22.9"],
    ),
    ("zero-speed", _set("traffic.traveling.speed_kmh", 0), ["speed_kmh:", "within (0, 200]"]),
    ("too-fast", _set("traffic.passing.speed_kmh", 250), ["speed_kmh:", "within (0, 200]"]),
    ("ego-too-fast", _set("ego.start.speed_kmh", 300), ["ego.start.speed_kmh:", "[0, 200]"]),
    ("negative-position", _set("ego.start.position_m", -5), ["position_m: must be >= 0"]),
    ("zero-episode", _set("episode.length_s", 0), ["episode.length_s:", "greater than 0"]),
    ("long-step", _set("episode.step_length_s", 2), ["step_length_s:", "less than or equal to 1"]),
    ("negative-seed", _set("seed", -1), ["seed:", "greater than or equal to 0"]),
    ("zero-action-scale", _set("ego.action_scale.accel_y", 0), ["action_scale.accel_y:"]),
    (
        "missing-network",
        _set("network.file", "no-such.net.xml"),
        ["network.file:", "no-such.net.xml does not exist", "network build"],
    ),
    (
        "side-mismatch",
        _set("network.driving_side", "right"),
        ["network.driving_side: 'right'", "built for 'left'-hand traffic"],
    ),
    (
        "side-mismatch-right-net",
        _set("network.file", str(RIGHT_NET)),
        ["network.driving_side: 'left'", "built for 'right'-hand traffic"],
    ),
    (
        "unknown-preset",
        _set("reward", "highway-papr"),
        ["reward: unknown reward preset 'highway-papr'", "known presets:", "highway-paper"],
    ),
    (
        "inline-unknown-item",
        _set("reward", {"terms": [{"item": "sped", "function": "target", "params": {}}]}),
        ["reward: terms[0]", "unknown item 'sped'", "known items:", "speed_kmh"],
    ),
    (
        "inline-unknown-function",
        _set("reward", {"terms": [{"item": "speed_kmh", "function": "targt", "params": {}}]}),
        ["unknown function 'targt'", "known functions:", "band"],
    ),
    (
        "inline-bad-param",
        _set(
            "reward",
            {
                "terms": [
                    {"item": "speed_kmh", "function": "target", "params": {"o": 1, "alpha": -1}}
                ]
            },
        ),
        ["reward: terms[0]", "'alpha'", "must be > 0"],
    ),
    (
        "inline-missing-terms",
        _set("reward", {"name": "mine"}),
        ["reward:", "missing key(s) terms"],
    ),
    (
        "inline-bad-gamma",
        _set("reward", {"gamma": 1.5, "terms": []}),
        ["reward:", "gamma must be in (0, 1)"],
    ),
    (
        "vehicle-unknown-param",
        _set("ego.vehicle", {"lenght": 4.5}),
        ["ego.vehicle: unknown ['lenght']", "allowed:", "'length'"],
    ),
    (
        "vehicle-negative",
        _set("ego.vehicle", {"width": -1.0}),
        ["ego.vehicle:", "VehicleParams.width", "> 0"],
    ),
    (
        "vehicle-wrong-type",
        _set("ego.vehicle", {"length": "long"}),
        ["ego.vehicle.length:", "valid number"],
    ),
    (
        "vehicle-inconsistent",
        _set("ego.vehicle", {"wheelbase": 6.0}),
        ["VehicleParams.wheelbase: must be less than length"],
    ),
]


@pytest.mark.parametrize(("mutate", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_field_is_a_one_line_config_error(tmp_path, highway_dict, mutate, expected):
    raw = copy.deepcopy(highway_dict)
    mutate(raw)
    path = write(tmp_path, raw)
    msg = config_error(path)
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


@pytest.mark.parametrize(
    ("mutate", "expected"), [b[1:] for b in BAD[:8]], ids=[b[0] for b in BAD[:8]]
)
def test_scenario_from_dict_names_the_source(highway_dict, mutate, expected):
    raw = copy.deepcopy(highway_dict)
    mutate(raw)
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(raw, source=Path("my/scenario.yaml"))
    assert str(info.value).startswith("my/scenario.yaml: ")
    assert expected[0] in str(info.value)


def test_network_path_is_relative_to_the_scenario_file(tmp_path, highway_dict):
    (tmp_path / "nets").mkdir()
    (tmp_path / "nets" / "ring.net.xml").write_bytes(LEFT_NET.read_bytes())
    (tmp_path / "scen").mkdir()
    highway_dict["network"]["file"] = "../nets/ring.net.xml"
    sc = load_scenario(write(tmp_path / "scen", highway_dict, "ok.yaml"))
    assert sc.network_path == (tmp_path / "nets" / "ring.net.xml").resolve()
    # the same relative path from elsewhere does not exist: an error naming it
    msg = config_error(write(tmp_path, highway_dict, "elsewhere.yaml"))
    assert "network.file:" in msg and "ring.net.xml does not exist" in msg


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("name: [unclosed\n", "not valid YAML"),
        ("name: x\n  bad: indent: here\n", "not valid YAML"),
        ("- a\n- b\n", "expected a mapping of fields at the top level"),
        ("just a string\n", "expected a mapping of fields at the top level"),
        ("", "expected a mapping of fields at the top level"),
    ],
    ids=["unclosed", "indent", "list", "scalar", "empty"],
)
def test_not_yaml_or_not_a_mapping(tmp_path, text, expected):
    msg = config_error(write(tmp_path, text))
    assert expected in msg


def test_missing_scenario_file(tmp_path):
    msg = config_error(tmp_path / "nope.yaml")
    assert "scenario file not found" in msg


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("not xml at all", "is not a SUMO network"),
        ('<?xml version="1.0"?>\n<routes></routes>\n', "is not a SUMO network"),
    ],
)
def test_network_that_is_not_a_net(tmp_path, highway_dict, content, expected):
    (tmp_path / "x.net.xml").write_text(content, encoding="utf-8")
    highway_dict["network"]["file"] = "x.net.xml"
    msg = config_error(write(tmp_path, highway_dict))
    assert "network.file:" in msg and expected in msg


# ---------------------------------------------------------------------------- CLI


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "sumo_rl_drive.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
        env=env,
    )


def test_cli_check_good_and_bad(tmp_path, highway_dict):
    good = write(tmp_path, highway_dict, "good.yaml")
    proc = run_cli("scenario", "check", str(good), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "ok" in proc.stdout and str(good) in proc.stdout
    highway_dict["traffic"]["traveling"]["density_per_km"] = [16, 8]
    bad = write(tmp_path, highway_dict)
    proc = run_cli("scenario", "check", str(bad), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(bad) in lines[0] and "traffic.traveling.density_per_km" in lines[0]
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_cli_build_of_a_bad_scenario_writes_nothing(tmp_path, highway_dict):
    highway_dict["ego"]["vehicle"] = {"lenght": 4.0}
    bad = write(tmp_path, highway_dict)
    out = tmp_path / "out"
    out.mkdir()
    proc = run_cli("scenario", "build", str(bad), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "ego.vehicle" in lines[0]
    assert list(out.iterdir()) == []
    fresh = tmp_path / "fresh"
    proc = run_cli("scenario", "build", str(bad), "--out", str(fresh), cwd=tmp_path)
    assert proc.returncode == 2
    assert not fresh.exists() or list(fresh.iterdir()) == []


def _sumo_binary() -> str:
    import sumo

    return str(Path(sumo.SUMO_HOME) / "bin" / "sumo")


@pytest.mark.sumo
def test_cli_build_runs_in_sumo_for_100_s(tmp_path):
    out = tmp_path / "gui"
    proc = run_cli(
        "scenario", "build", str(ROUTES / "highway.yaml"), "--out", str(out), cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["highway.net.xml", "highway.rou.xml", "highway.sumocfg"]
    routes = ET.parse(out / "highway.rou.xml").getroot()
    vehicles = routes.findall("vehicle")
    assert len(vehicles) >= 2 and any(v.get("id") == "ego" for v in vehicles)
    stats = tmp_path / "stats.xml"
    import sumo

    cmd = [
        _sumo_binary(),
        "-c", str(out / "highway.sumocfg"),
        "--end", "100",
        "--statistic-output", str(stats),
        "--no-step-log", "true",
    ]  # fmt: skip
    sim = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "SUMO_HOME": sumo.SUMO_HOME},
    )
    assert sim.returncode == 0, sim.stderr
    root = ET.parse(stats).getroot()
    veh = root.find("vehicles")
    assert veh is not None
    assert int(veh.get("loaded")) == len(vehicles)
    assert int(veh.get("inserted")) == len(vehicles)
    assert int(veh.get("running")) == len(vehicles)  # no vehicle lost after 100 s
    assert int(root.find("safety").get("collisions")) == 0
    assert int(root.find("teleports").get("total")) == 0


def test_the_shipped_circuits_load_and_take_no_traffic(highway_dict: dict[str, Any]) -> None:
    courses = sorted((ROOT / "routes" / "circuits").glob("*.yaml"))
    assert len(courses) == 11  # ten training courses and the held-out one
    checks = sorted((ROOT / "routes" / "circuits-check").glob("*.yaml"))
    assert [p.stem for p in checks] == ["check-a", "check-b"]  # two more held out
    for path in courses + checks:
        sc = load_scenario(path)
        assert sc.circuit and sc.network_path.is_file()
        assert sc.ego.vehicle_params().friction_mu == 1.0
    with_cars = {**highway_dict, "circuit": True}
    with pytest.raises(ConfigError, match="circuit: true takes no background traffic"):
        scenario_from_dict(with_cars)


def test_with_random_start_moves_only_the_start_position():
    circuit = load_scenario(ROOT / "routes" / "circuits" / "test-course.yaml")
    moved = circuit.with_random_start()
    assert circuit.ego.start.position_m == 0 and moved.ego.start.position_m == "random"
    assert moved.ego.start.model_copy(update={"position_m": 0}) == circuit.ego.start
    assert moved.model_copy(update={"ego": circuit.ego}) == circuit
