"""Trainer checks that need no worker process: config, out_dir, resume preconditions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import torch
import yaml
from helpers import make_toy_env

from sumo_rl_drive.a3c.checkpoint import Progress, save_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.a3c.trainer import TrainConfig, train
from sumo_rl_drive.errors import CheckpointError, ConfigError

AGENT = AgentConfig(hidden_sizes=(8,))


def _config(out: Path, **kw: Any) -> TrainConfig:
    args: dict[str, Any] = {"steps": 100, **kw}
    return TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, **args)


def _checkpoint(out: Path, agent: AgentConfig, obs: int = 3, step: int = 100) -> None:
    out.mkdir(parents=True, exist_ok=True)
    actor, critic = build_models(obs, 2, agent)
    shared = SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=1e-3),
        SharedRMSprop(critic.parameters(), lr=1e-3),
    )
    save_checkpoint(
        out / "checkpoint.pt",
        shared,
        agent,
        obs,
        2,
        Progress(global_step=step),
        seed=0,
        worker_launches=(1, 1),
    )


@pytest.mark.parametrize(
    ("field", "value"), [("steps", 0), ("workers", 0), ("seed", -1), ("start_method", "fork")]
)
def test_bad_train_config(tmp_path: Path, field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f"'{field}'"):
        _config(tmp_path, **{field: value})


def test_fresh_run_refuses_a_directory_that_holds_a_run(tmp_path: Path) -> None:
    _checkpoint(tmp_path, AGENT)
    with pytest.raises(ConfigError, match="pass --resume"):
        train(_config(tmp_path))


def test_resume_needs_a_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="no checkpoint"):
        train(_config(tmp_path, resume=True))


def test_resume_refuses_other_sizes(tmp_path: Path) -> None:
    _checkpoint(tmp_path / "a", AgentConfig(hidden_sizes=(16,)))
    with pytest.raises(CheckpointError, match="hidden sizes"):
        train(_config(tmp_path / "a", resume=True))
    _checkpoint(tmp_path / "b", AGENT, obs=5)
    with pytest.raises(CheckpointError, match="obs/action sizes 5/2"):
        train(_config(tmp_path / "b", resume=True))


def test_init_from_refuses_other_networks_and_resume(tmp_path: Path) -> None:
    _checkpoint(tmp_path / "src", AgentConfig(hidden_sizes=(16,)))
    src = tmp_path / "src" / "checkpoint.pt"
    with pytest.raises(CheckpointError, match="hidden sizes"):
        train(_config(tmp_path / "a", init_from=src))
    with pytest.raises(CheckpointError, match="no checkpoint"):
        train(_config(tmp_path / "b", init_from=tmp_path / "missing.pt"))
    with pytest.raises(ConfigError, match="'init_from'"):
        _config(tmp_path / "c", init_from=src, resume=True)


def test_resume_at_the_budget_is_a_no_op(tmp_path: Path) -> None:
    _checkpoint(tmp_path, AGENT, step=100)
    summary = train(_config(tmp_path, resume=True, resolved_config={"note": Path("x")}))
    assert summary.global_step == 100 and summary.worker_restarts == 0
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["note"] == "x" and config["train"]["resumed_from_step"] == 100
    assert (
        torch.load(tmp_path / "checkpoint.pt", weights_only=True)["progress"]["global_step"] == 100
    )
