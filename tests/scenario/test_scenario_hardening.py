"""Bad scenario and agent files at the edges: unreadable files, hostile YAML, values of the
right type that make no sense. Each is one ConfigError line naming the file (and the
field), never a traceback, a hang or a huge message."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from helpers import LEFT_NET, ROUTES

from sumo_rl_drive.a3c.config import load_agent
from sumo_rl_drive.cli import main
from sumo_rl_drive.config_files import MAX_FILE_BYTES
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.scenario import load_scenario, scenario_from_dict
from sumo_rl_drive.scenario_set import load_scenario_or_set
from sumo_rl_drive.seeds import MAX_SEED


def one_line_error(path: Path, loader: Any = load_scenario) -> str:
    with pytest.raises(ConfigError) as info:
        loader(path)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400, msg
    assert msg.startswith(str(path)), msg
    return msg


def _set(raw: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    node = raw
    *parents, last = dotted.split(".")
    for key in parents:
        node = node.setdefault(key, {})
    node[last] = value
    return raw


# ---------------------------------------------------------------------------- reading


@pytest.mark.parametrize(
    ("kind", "expected"),
    [
        ("latin-1", "not UTF-8 text"),
        ("utf-16", "not UTF-8 text"),
        ("binary", "not"),
        ("directory", "cannot read scenario file"),
        ("symlink-loop", "cannot read scenario file"),
        ("deep", "nested too deeply"),
        ("huge", f"over {MAX_FILE_BYTES} bytes"),
        ("duplicate", "duplicate key 'name' on line 2"),
    ],
)
def test_files_that_cannot_be_read(tmp_path: Path, kind: str, expected: str) -> None:
    path = tmp_path / "bad.yaml"
    if kind == "latin-1":
        path.write_bytes("name: autobahn-süd\n".encode("latin-1"))
    elif kind == "utf-16":
        path.write_bytes("name: highway\n".encode("utf-16"))
    elif kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif kind == "directory":
        path.mkdir()
    elif kind == "symlink-loop":
        os.symlink(tmp_path / "other.yaml", path)
        os.symlink(path, tmp_path / "other.yaml")
    elif kind == "deep":
        path.write_text("name: " + "[" * 5000 + "]" * 5000 + "\n")
    elif kind == "huge":
        path.write_text("name: x\n" + "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    else:
        path.write_text("name: a\nname: b\n")
    assert expected in one_line_error(path)


def test_an_alias_bomb_is_refused_at_once(tmp_path: Path) -> None:
    """Nine aliases per level, nine levels: 9**9 strings once expanded ("billion laughs")."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, 10):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\nname: *a9\n")
    t0 = time.perf_counter()
    for loader in (load_scenario, load_agent):
        assert "aliases expanded" in one_line_error(path, loader)
    assert time.perf_counter() - t0 < 30  # the bomb is not expanded (it never returned)


def test_a_big_value_is_not_echoed_whole(tmp_path: Path, highway_dict: dict[str, Any]) -> None:
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(_set(highway_dict, "ego.start.position_m", list(range(5000)))))
    assert "..." in one_line_error(path)


# ---------------------------------------------------------------------------- values


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("traffic.traveling.speed_kmh", True, "expected a number"),
        ("traffic.passing.density_per_km", [True, 3], "expected a number"),
        ("seed", True, "expected a number"),
        ("name", "", "name: String should match pattern"),
        ("name", "../../etc/highway", "name: String should match pattern"),
        ("seed", MAX_SEED + 1, f"less than or equal to {MAX_SEED}"),
        ("seed", 2**70, "seed:"),
        ("ego.start.position_m", 5000.0, "beyond the ring, which is 1769.9 m long"),
        ("ego.vehicle", {"length": 1e6}, "VehicleParams.length: at most 25"),
        ("ego.vehicle", {"max_speed": 1e4}, "VehicleParams.max_speed: at most 120"),
        ("episode.step_length_s", 0.0001, "greater than or equal to 0.001"),
        ("episode.step_length_s", 0.0015, "whole number of milliseconds"),
        ("episode.length_s", 0.05, "shorter than one step"),
    ],
)
def test_values_of_the_right_type_that_make_no_sense(
    tmp_path: Path, highway_dict: dict[str, Any], field: str, value: Any, expected: str
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_set(highway_dict, field, value)))
    assert expected in one_line_error(path)


def test_names_users_write_still_load(highway_dict: dict[str, Any]) -> None:
    for name in ("highway", "highway-dense", "A1 Köln+Bonn_2.v3"):
        assert scenario_from_dict({**highway_dict, "name": name}).name == name


@pytest.mark.parametrize("kind", ["truncated", "not-a-ring"])
def test_scenario_check_refuses_a_network_the_env_cannot_drive(
    tmp_path: Path, highway_dict: dict[str, Any], kind: str, capsys: Any
) -> None:
    net = tmp_path / "bad.net.xml"
    text = LEFT_NET.read_text()
    if kind == "truncated":
        net.write_text(text[: len(text) // 2])
    else:  # a net without one of the ring's edges
        start = text.index('<edge id="south"')
        net.write_text(text[:start] + text[text.index("</edge>", start) + len("</edge>") :])
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_set(highway_dict, "network.file", str(net))))
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "network.file:" in err and "bad.net.xml" in err, err


def test_the_shipped_scenarios_still_load() -> None:
    for path in sorted([*ROUTES.glob("*.yaml"), *ROUTES.glob("*/*.yaml")]):
        assert load_scenario_or_set(path).name == path.stem
