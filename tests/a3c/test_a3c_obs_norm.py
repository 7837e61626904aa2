"""Running observation normalisation: the statistics against numpy, and its round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import shared_models

from sumo_rl_drive.a3c.checkpoint import Progress, load_policy, save_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.obs_norm import NORM_CLIP_STD, ObsNorm
from sumo_rl_drive.a3c.update import sync_local

AGENT = AgentConfig(hidden_sizes=(8,), obs_normalization=True)


def test_batches_merge_to_the_mean_and_variance_of_all_of_them() -> None:
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 4)) * [1, 10, 0.1, 1] for n in (1, 7, 40, 3)]
    norm = ObsNorm(4)
    for b in batches:
        norm.update(torch.as_tensor(b, dtype=torch.float32))
    every = np.concatenate(batches).astype(np.float32).astype(np.float64)
    assert float(norm.count) == len(every)
    np.testing.assert_allclose(norm.mean.numpy(), every.mean(axis=0), rtol=1e-9)
    np.testing.assert_allclose(norm.var.numpy(), every.var(axis=0), rtol=1e-9)


def test_normalises_clips_and_starts_as_identity() -> None:
    norm = ObsNorm(2)
    x = torch.tensor([[1.0, -2.0]])
    assert torch.equal(norm(x), x)  # nothing seen yet
    norm.update(torch.tensor([[0.0, 10.0], [2.0, 10.0]]))  # mean (1, 10), var (1, 0)
    out = norm(torch.tensor([[3.0, 10.0], [100.0, 9.0]]))
    assert out[0].tolist() == pytest.approx([2.0, 0.0], abs=1e-6)
    assert out[1].tolist() == [
        NORM_CLIP_STD,
        -NORM_CLIP_STD,
    ]  # a never-varying feature off its value clips


def test_workers_pull_and_checkpoints_keep_the_statistics(tmp_path: Path) -> None:
    shared = shared_models(AGENT, 3, 2)
    batch = torch.tensor([[1.0, 2.0, 3.0], [3.0, 2.0, 1.0]])
    for net in (shared.actor, shared.critic):
        assert net.obs_norm is not None
        net.obs_norm.update(batch)
    local, _ = build_models(3, 2, AGENT)
    sync_local(local, shared.actor)
    assert local.obs_norm is not None and float(local.obs_norm.count) == 2.0
    path = tmp_path / "checkpoint.pt"
    progress = Progress(global_step=1, episodes=0, collisions=0, sim_time_s=0.0, wall_time_s=0.0)
    save_checkpoint(path, shared, AGENT, 3, 2, progress, seed=0, worker_launches=())
    policy, _ = load_policy(path)
    obs = np.array([1.0, 2.0, 3.0], dtype=np.float32)
    with torch.no_grad():
        expected = shared.actor(torch.as_tensor(obs))[0].clamp(-1, 1).numpy()
    np.testing.assert_allclose(policy.act(obs), expected, rtol=1e-6)
    assert policy.actor.obs_norm is not None
    assert float(policy.actor.obs_norm.mean[0]) == 2.0
