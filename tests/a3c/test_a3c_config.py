"""AgentConfig defaults (paper Table 2), the shipped YAML, and one-line ConfigErrors."""

from __future__ import annotations

from pathlib import Path

import pydantic
import pytest

from sumo_rl_drive.a3c.config import AgentConfig, load_agent
from sumo_rl_drive.errors import ConfigError

PAPER_YAML = Path(__file__).resolve().parents[2] / "agents" / "a3c-paper.yaml"


def test_defaults_are_the_papers_table_2() -> None:
    agent = AgentConfig()
    assert agent.hidden_sizes == (500, 500)
    assert agent.variance_offset == 0.04
    assert agent.gamma == 0.99
    assert agent.t_max == 40
    assert agent.lr_actor == 1e-4
    assert agent.lr_critic == 5e-5


def test_shipped_paper_file_loads_to_the_defaults() -> None:
    assert load_agent(PAPER_YAML) == AgentConfig()


def test_every_field_is_documented_and_in_the_shipped_file() -> None:
    text = PAPER_YAML.read_text()
    for name, info in AgentConfig.model_fields.items():
        assert info.description, name
        assert f"\n{name}:" in text, name


def test_partial_file_keeps_defaults_and_null_grad_norm(tmp_path: Path) -> None:
    path = tmp_path / "a.yaml"
    path.write_text("hidden_sizes: [16, 8]\nmax_grad_norm: null\n")
    agent = load_agent(path)
    assert agent.hidden_sizes == (16, 8)
    assert agent.max_grad_norm is None
    assert agent.t_max == 40


def test_config_is_frozen() -> None:
    with pytest.raises(pydantic.ValidationError):
        AgentConfig().gamma = 0.5


@pytest.mark.parametrize(
    ("text", "field", "allowed"),
    [
        ("gamma: 1.5\n", "gamma", "less than 1"),
        ("t_max: 0\n", "t_max", "greater than or equal to 1"),
        ("lr_actor: fast\n", "lr_actor", "valid number"),
        ("hidden_sizes: [500, -1]\n", "hidden_sizes.1", "greater than or equal to 1"),
        ("hidden_sizes: [1000000, 1000000]\n", "hidden_sizes.0", "less than or equal to 4096"),
        ("lr_actor: .inf\n", "lr_actor", "finite number"),
        ("entropy_beta: .nan\n", "entropy_beta", "finite number"),
        ("obs_normalization: 1.5\n", "obs_normalization", "valid boolean"),
        ("t_max: true\n", "t_max", "expected a number"),
        ("learning_rate: 0.1\n", "learning_rate", "allowed: hidden_sizes"),
        ("action_frame: world\n", "action_frame", "'vehicle', 'road', 'lane' or 'lane-choice'"),
        ("lane_choice_band: 1.0\n", "lane_choice_band", "less than 1"),
        ("lane_choice_band: -0.1\n", "lane_choice_band", "greater than or equal to 0"),
        ("training_guard_penalty: -1\n", "training_guard_penalty", "greater than or equal to 0"),
        ("ray_angles_deg: [-90, 0, 90]\n", "ray_angles_deg", "must list 10 angles (got 3)"),
        (
            f"ray_angles_deg: {[-90, -70, -50, -30, -10, 10, 30, 50, 70, 80]}\n",
            "ray_angles_deg",
            "symmetric about 0",
        ),
        (
            f"ray_angles_deg: {[-120, -70, -50, -30, -10, 10, 30, 50, 70, 120]}\n",
            "ray_angles_deg",
            "within [-90, 90]",
        ),
        ("curvature_preview_m: [100]\n", "curvature_preview_m", "must list 2 to 33 edges"),
        (
            "curvature_preview_m: [0, 50, 50, 100]\n",
            "curvature_preview_m",
            "must ascend strictly within [0, 1000] m",
        ),
        ("curvature_preview_m: [-5, 50]\n", "curvature_preview_m", "within [0, 1000] m"),
    ],
)
def test_bad_field_names_file_field_and_what_is_allowed(
    tmp_path: Path, text: str, field: str, allowed: str
) -> None:
    path = tmp_path / "agent.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_agent(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    assert f"{path}: {field}: " in message  # the same form as a scenario file's errors
    assert allowed in message


def test_a_check_across_fields_names_both_not_the_whole_file(tmp_path: Path) -> None:
    path = tmp_path / "agent.yaml"
    path.write_text("variance_offset: 0.25\ninitial_variance: 0.09\n")
    with pytest.raises(ConfigError) as info:
        load_agent(path)
    assert str(info.value) == f"{path}: initial_variance 0.09 must exceed variance_offset 0.25"


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "gamma: [0.9\n"])
def test_not_a_mapping_or_not_yaml(tmp_path: Path, text: str) -> None:
    path = tmp_path / "agent.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="agent.yaml"):
        load_agent(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="agent file not found"):
        load_agent(tmp_path / "nope.yaml")


@pytest.mark.parametrize("kind", ["directory", "latin-1"])
def test_an_unreadable_file_is_one_line(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "agent.yaml"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes("gamma: 0.9 # café\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"agent.yaml: cannot read agent file \(") as info:
        load_agent(path)
    assert "\n" not in str(info.value)
