"""A checkpoint's policy and the env it was trained to drive in."""

from __future__ import annotations

from pathlib import Path

from sumo_rl_drive.a3c.checkpoint import Checkpoint
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import EgoDriver
from sumo_rl_drive.errors import CheckpointError
from sumo_rl_drive.scenario import Scenario


def policy_env(
    ckpt: Checkpoint, scenario: str | Path | Scenario, ego_driver: EgoDriver = "policy"
) -> HighwayCruiseEnv:
    """The highway env on ``scenario`` with the env settings ``ckpt`` was trained in (its
    action frame, lane-choice band and observation).

    Raises:
        CheckpointError: the checkpoint's networks do not fit this env's spaces.
    """
    env = HighwayCruiseEnv(
        scenario,
        ego_driver=ego_driver,
        action_frame=ckpt.action_frame,
        observation=ckpt.agent.observation,
        lane_choice_band=ckpt.agent.lane_choice_band,
    )
    obs_shape, action_shape = env.observation_space.shape, env.action_space.shape
    if (obs_shape, action_shape) != ((ckpt.obs_size,), (ckpt.action_size,)):
        env.close()
        raise CheckpointError(
            f"{ckpt.path}: made for obs/action sizes {ckpt.obs_size}/{ckpt.action_size}, "
            f"the env has {obs_shape}/{action_shape}"
        )
    return env
