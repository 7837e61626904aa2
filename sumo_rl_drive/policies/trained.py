"""A checkpoint's policy and the env it was trained to drive in."""

from __future__ import annotations

from pathlib import Path

from sumo_rl_drive.a3c.checkpoint import Checkpoint
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import EgoDriver
from sumo_rl_drive.scenario import Scenario


def policy_env(
    ckpt: Checkpoint, scenario: str | Path | Scenario, ego_driver: EgoDriver = "policy"
) -> HighwayCruiseEnv:
    """The highway env on ``scenario`` with the env settings ``ckpt`` was trained in."""
    return HighwayCruiseEnv(scenario, ego_driver=ego_driver, action_frame=ckpt.action_frame)
