"""Shipped data and names (``sumo_rl_drive/builtin.py``), SUMO-free: a bare name is the
shipped file, a path stays a path, an unknown name is one line naming the shipped ones,
the list commands, and every CLI option's help."""

from __future__ import annotations

import argparse
import ast
from collections.abc import Callable
from pathlib import Path

import gymnasium
import pytest

from sumo_rl_drive import ENV_ID, builtin
from sumo_rl_drive.builtin import (
    is_name,
    resolve_agent,
    resolve_checkpoint,
    resolve_scenario,
)
from sumo_rl_drive.cli import build_parser, main
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.scenario import load_scenario
from sumo_rl_drive.scenario_set import as_set, load_scenario_or_set

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted(p.stem for p in (ROOT / "routes").glob("*.yaml"))
AGENTS = sorted(p.stem for p in (ROOT / "agents").glob("*.yaml"))
CHECKPOINTS = sorted(p.stem for p in (ROOT / "agents").glob("*.pt"))


def test_the_checkout_is_the_data_of_an_editable_install() -> None:
    assert not builtin.INSTALLED_DATA.exists()  # only a built package has sumo_rl_drive/data
    assert builtin.data_root() == ROOT


def test_bare_names_are_the_shipped_files() -> None:
    assert resolve_scenario("highway") == ROOT / "routes" / "highway.yaml"
    assert resolve_scenario("highway-dense") == ROOT / "routes" / "highway-dense.yaml"
    assert resolve_agent("a3c-road-frame") == ROOT / "agents" / "a3c-road-frame.yaml"
    assert resolve_checkpoint("highway-a3c") == ROOT / "agents" / "highway-a3c.pt"
    assert resolve_checkpoint("circuit-a3c") == ROOT / "agents" / "circuit-a3c.pt"
    assert builtin.names(builtin.SCENARIO) == SCENARIOS
    assert builtin.names(builtin.AGENT) == AGENTS
    assert (
        builtin.names(builtin.CHECKPOINT)
        == CHECKPOINTS
        == ["circuit-a3c", "highway-a3c", "highway-a3c-s17", "highway-a3c-v1"]
    )


def test_the_defaults_are_shipped() -> None:
    assert builtin.DEFAULT_SCENARIO in SCENARIOS
    assert builtin.DEFAULT_AGENT in AGENTS
    assert builtin.DEFAULT_CHECKPOINT in CHECKPOINTS


@pytest.mark.parametrize(
    "value",
    [
        "routes/highway.yaml",
        "highway.yaml",  # an extension: a file in the current directory
        "./highway",
        "/nowhere/highway",
        "runs/x/checkpoint.pt",
        "",
        ".",
        "..",
    ],
)
def test_a_path_stays_a_path(value: str) -> None:
    assert not is_name(value)
    for resolve in (resolve_scenario, resolve_agent, resolve_checkpoint):
        assert resolve(value) == Path(value)


def test_a_path_object_is_always_a_path() -> None:
    assert not is_name(Path("highway"))
    assert resolve_scenario(Path("highway")) == Path("highway")


def test_a_relative_path_still_works_from_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    sc = load_scenario(resolve_scenario("routes/highway.yaml"))
    assert sc.network_path == ROOT / "networks" / "ring-r200-lefthand.net.xml"


@pytest.mark.parametrize(
    ("resolve", "kind", "shipped"),
    [
        (resolve_scenario, "scenario", SCENARIOS),
        (resolve_agent, "agent", AGENTS),
        (resolve_checkpoint, "checkpoint", CHECKPOINTS),
    ],
)
def test_an_unknown_name_lists_the_shipped_ones(
    resolve: Callable[[str], Path], kind: str, shipped: list[str]
) -> None:
    with pytest.raises(ConfigError) as err:
        resolve("nope")
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"nope: no shipped {kind} of that name; shipped: ")
    assert ", ".join(shipped) in msg


def test_names_are_of_their_kind() -> None:
    """An agent name is no checkpoint and the other way round."""
    with pytest.raises(ConfigError, match="no shipped agent"):
        resolve_agent("highway-a3c")
    with pytest.raises(ConfigError, match="no shipped checkpoint"):
        resolve_checkpoint("a3c-paper")
    with pytest.raises(ConfigError, match="no shipped scenario"):
        resolve_scenario("a3c-paper")


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_shipped_scenario_loads(name: str) -> None:
    sc = load_scenario_or_set(resolve_scenario(name))
    assert all(m.network_path.parent == ROOT / "networks" for m in as_set(sc).members)


def test_an_installed_copy_comes_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    (data / "routes").mkdir(parents=True)
    (data / "routes" / "only-here.yaml").write_text("# Only here.\nname: x\n", encoding="utf-8")
    monkeypatch.setattr(builtin, "INSTALLED_DATA", data)
    assert builtin.data_root() == data
    assert resolve_scenario("only-here") == data / "routes" / "only-here.yaml"
    with pytest.raises(ConfigError, match="shipped: only-here "):
        resolve_scenario("highway")


def test_no_data_at_all_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "site" / "sumo_rl_drive"
    package.mkdir(parents=True)
    monkeypatch.setattr(builtin, "PACKAGE_DIR", package)
    monkeypatch.setattr(builtin, "INSTALLED_DATA", package / "data")
    with pytest.raises(ConfigError, match="the shipped data is missing") as err:
        resolve_scenario("highway")
    assert "\n" not in str(err.value)
    assert resolve_scenario("x/highway.yaml") == Path("x/highway.yaml")  # paths need no data


def test_setup_py_ships_what_builtin_reads() -> None:
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    assigned = {
        node.targets[0].id: node.value
        for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)
    }
    assert ast.literal_eval(assigned["SHIPPED_DATA"]) == builtin.SHIPPED_DATA
    manifest = (ROOT / "MANIFEST.in").read_text(encoding="utf-8").split("\n")
    for folder, patterns in builtin.SHIPPED_DATA.items():
        for pattern in patterns:
            assert f"include {folder}/{pattern}" in manifest


def test_the_env_defaults_to_the_shipped_scenario(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # no routes/ here
    env = gymnasium.make(ENV_ID)
    try:
        assert isinstance(env.unwrapped, HighwayCruiseEnv)
        assert env.unwrapped.scenario.source == ROOT / "routes" / "highway.yaml"
    finally:
        env.close()
    env = gymnasium.make(ENV_ID, scenario="highway-dense")
    try:
        assert isinstance(env.unwrapped, HighwayCruiseEnv)
        assert env.unwrapped.scenario.name == "highway-dense"
    finally:
        env.close()
    with pytest.raises(ConfigError, match="nope: no shipped scenario"):
        gymnasium.make(ENV_ID, scenario="nope")


def _lines(capsys: pytest.CaptureFixture[str], argv: list[str]) -> list[str]:
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert err == ""
    return out.splitlines()


def test_scenario_list(capsys: pytest.CaptureFixture[str]) -> None:
    lines = _lines(capsys, ["scenario", "list"])
    assert [line.split()[0] for line in lines] == SCENARIOS
    highway = lines[SCENARIOS.index("highway")]
    assert "The paper's highway-cruising setting" in highway


def test_agent_list(capsys: pytest.CaptureFixture[str]) -> None:
    lines = _lines(capsys, ["agent", "list"])
    assert [line.split()[0] for line in lines] == AGENTS + CHECKPOINTS
    assert all(line.split()[1] == "--agent" for line in lines[: len(AGENTS)])
    assert all(line.split()[1] == "--checkpoint" for line in lines[len(AGENTS) :])
    (default,) = [line for line in lines if "evaluate --policy a3c's default" in line]
    assert default.split()[0] == "highway-a3c"
    assert "A3C as in the paper's appendix (Table 2)." in lines[AGENTS.index("a3c-paper")]


def test_scenario_check_takes_a_name(capsys: pytest.CaptureFixture[str]) -> None:
    (line,) = _lines(capsys, ["scenario", "check", "highway-righthand"])
    assert line.startswith("highway-righthand: ok (highway-righthand: right-hand")


@pytest.mark.parametrize(
    "argv",
    [
        ["scenario", "check", "nope"],
        ["train", "--scenario", "nope", "--out", "x"],
        ["train", "--agent", "nope", "--out", "x"],
        ["evaluate", "--policy", "sumo", "--scenario", "nope", "--out", "x"],
        ["reward", "plot", "--scenario", "nope", "--out", "x.png"],
    ],
    ids=lambda argv: " ".join(argv[:2]),
)
def test_an_unknown_name_on_the_command_line_is_one_line(
    argv: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("sumo-rl-drive: error: nope: no shipped ")
    assert list(tmp_path.iterdir()) == []


def _commands(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> list[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every (sub)command's parser that has no subcommands of its own."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [(path, parser)]
    found = []
    for name, sub in subs[0].choices.items():
        found += _commands(sub, (*path, name))
    return found


def test_every_option_says_what_it_takes_and_its_default() -> None:
    commands = _commands(build_parser())
    assert {" ".join(path) for path, _ in commands} >= {"scenario list", "agent list", "train"}
    for path, parser in commands:
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            where = f"{' '.join(path)} {action.option_strings or action.dest}"
            assert action.help, where
            text = action.help % {"default": action.default}
            assert "default" in text or "required" in text, where
            takes_value = action.nargs != 0
            if takes_value and action.choices is None:
                assert action.metavar and action.metavar.upper() == action.metavar, where
