"""The highway evaluator of ``train --eval-every`` on real SUMO, with the shipped policy."""

from __future__ import annotations

import pytest
from helpers import ROOT, ROUTES

from sumo_rl_drive.a3c.checkpoint import read_checkpoint
from sumo_rl_drive.evaluation import in_training
from sumo_rl_drive.evaluation.in_training import HighwayEvaluator
from sumo_rl_drive.scenario import load_scenario

pytestmark = pytest.mark.sumo


def test_the_shipped_policy_is_evaluated_on_fixed_seeds_with_one_env() -> None:
    ckpt = read_checkpoint(ROOT / "agents" / "highway-a3c.pt")
    sc = load_scenario(ROUTES / "highway.yaml")
    short = sc.model_copy(update={"episode": sc.episode.model_copy(update={"length_s": 5.0})})
    evaluator = HighwayEvaluator(
        (short,), 2, 1000, action_frame=ckpt.action_frame, observation=ckpt.agent.observation
    )
    args = (ckpt.payload["actor"], ckpt.agent, ckpt.obs_size, ckpt.action_size)
    (first,) = evaluator(*args)
    env = in_training._cached["env"]
    (again,) = evaluator(*args)
    assert in_training._cached["env"] is env  # SUMO kept between evaluations
    assert first == again  # the same seeds, the mean action: the same figures
    assert first.scenario == "highway" and first.episodes == 2
    assert first.collisions == first.offroad == 0  # 5 s starts the shipped policy survives
    assert 80 < first.mean_speed_kmh < 140 and first.mean_return > 0
    env.close()
    in_training._cached.clear()
