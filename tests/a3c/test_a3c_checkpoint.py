"""Checkpoint round trip, atomic NaN refusal, typed errors, and the evaluation policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from helpers import ROUTES

from sumo_rl_drive.a3c import checkpoint as checkpoint_module
from sumo_rl_drive.a3c.checkpoint import (
    Progress,
    load_policy,
    read_checkpoint,
    restore_shared,
    save_checkpoint,
)
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.errors import CheckpointError, TrainingError

AGENT = AgentConfig(hidden_sizes=(16, 8))
PROGRESS = Progress(global_step=1234, episodes=56, collisions=7, sim_time_s=98.7, wall_time_s=6.5)


def _shared(seed: int, agent: AgentConfig = AGENT, obs: int = 3, act: int = 2) -> SharedModels:
    torch.manual_seed(seed)
    actor, critic = build_models(obs, act, agent)
    shared = SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=1e-3),
        SharedRMSprop(critic.parameters(), lr=1e-3),
    )
    for net, opt in ((actor, shared.actor_opt), (critic, shared.critic_opt)):
        for p in net.parameters():
            p.grad = torch.randn_like(p)
        opt.step()
    return shared


def _save(path: Path, shared: SharedModels) -> None:
    save_checkpoint(path, shared, AGENT, 3, 2, PROGRESS, seed=9, worker_launches=(2, 1))


def test_round_trip_restores_weights_optimizer_state_and_counters(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    src = _shared(0)
    _save(path, src)
    ckpt = read_checkpoint(path)
    assert (ckpt.agent, ckpt.obs_size, ckpt.action_size) == (AGENT, 3, 2)
    assert ckpt.progress == PROGRESS
    assert (ckpt.seed, ckpt.worker_launches) == (9, (2, 1))
    dst = _shared(1)
    restore_shared(ckpt, dst)
    for a, b in zip(src.actor.state_dict().values(), dst.actor.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    for p, q in zip(src.critic.parameters(), dst.critic.parameters(), strict=True):
        assert torch.equal(
            src.critic_opt.state[p]["square_avg"], dst.critic_opt.state[q]["square_avg"]
        )
    assert not list(tmp_path.glob(".*tmp"))  # no temp file left behind


def test_loads_with_weights_only(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    _save(path, _shared(0))
    payload = torch.load(path, weights_only=True)
    assert payload["progress"]["global_step"] == 1234


def test_non_finite_weights_are_refused_and_the_old_file_survives(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    shared = _shared(0)
    _save(path, shared)
    before = path.read_bytes()
    with torch.no_grad():
        next(shared.critic.parameters())[0] = float("nan")
    with pytest.raises(TrainingError, match="non-finite"):
        _save(path, shared)
    assert path.read_bytes() == before


@pytest.mark.parametrize("content", [b"", b"not a checkpoint at all", None])
def test_corrupt_or_truncated_file(tmp_path: Path, content: bytes | None) -> None:
    path = tmp_path / "checkpoint.pt"
    if content is None:  # a real checkpoint cut in half
        _save(path, _shared(0))
        content = path.read_bytes()[: path.stat().st_size // 2]
    path.write_bytes(content)
    with pytest.raises(CheckpointError, match="not a readable checkpoint") as info:
        read_checkpoint(path)
    assert "\n" not in str(info.value)


def test_missing_file_and_missing_keys(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="no checkpoint"):
        read_checkpoint(tmp_path / "checkpoint.pt")
    path = tmp_path / "checkpoint.pt"
    _save(path, _shared(0))
    payload = torch.load(path, weights_only=True)
    del payload["critic_optimizer"]
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="critic_optimizer"):
        read_checkpoint(path)


def test_weights_that_do_not_fit_the_model(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    _save(path, _shared(0))
    ckpt = read_checkpoint(path)
    other = _shared(0, obs=4)
    with pytest.raises(CheckpointError, match="size mismatch for trunk.0.weight") as info:
        restore_shared(ckpt, other)
    assert "\n" not in str(info.value)


def test_bad_agent_in_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    _save(path, _shared(0))
    payload = torch.load(path, weights_only=True)
    payload["agent"]["gamma"] = 3.0
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="gamma"):
        read_checkpoint(path)


def test_load_policy_acts_with_the_mean(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    shared = _shared(0)
    _save(path, shared)
    policy, ckpt = load_policy(path)
    assert ckpt.progress.global_step == 1234 and (ckpt.obs_size, ckpt.action_size) == (3, 2)
    assert ckpt.agent.hidden_sizes == (16, 8)
    obs = np.array([0.2, -0.1, 0.5], dtype=np.float32)
    action = policy.act(obs)
    with torch.no_grad():
        mean, _ = shared.actor(torch.as_tensor(obs))
    assert action.dtype == np.float32 and action.shape == (2,)
    np.testing.assert_allclose(action, mean.numpy(), rtol=1e-6)
    batch = policy.act(np.stack([obs, obs]), deterministic=False)
    assert batch.shape == (2, 2) and np.all(np.abs(batch) <= 1.0)
    assert not np.allclose(batch[0], action)
    with pytest.raises(ValueError, match="features"):
        policy.act(np.zeros(5, dtype=np.float32))


@pytest.mark.parametrize("frame", ["vehicle", "road", "lane"])
def test_evaluation_acts_in_the_checkpoints_action_frame(tmp_path: Path, frame: str) -> None:
    from sumo_rl_drive.env.observation import OBS_SIZE
    from sumo_rl_drive.evaluation.evaluate import make_actor
    from sumo_rl_drive.policies.trained import policy_env

    path = tmp_path / "checkpoint.pt"
    agent = AGENT.model_copy(update={"action_frame": frame})
    shared = _shared(0, agent, obs=OBS_SIZE)
    save_checkpoint(path, shared, agent, OBS_SIZE, 2, PROGRESS, seed=9, worker_launches=())
    act, ckpt = make_actor("a3c", str(path), seed=0)
    assert ckpt is not None and ckpt.action_frame == frame
    env = policy_env(ckpt, ROUTES / "highway.yaml")
    assert env.action_frame == frame
    env.close()
    assert act(np.zeros(OBS_SIZE, np.float32), None).shape == (2,)  # type: ignore[arg-type]


def test_evaluation_drives_in_the_checkpoints_lane_choice_band(tmp_path: Path) -> None:
    from sumo_rl_drive.env.observation import OBS_SIZE
    from sumo_rl_drive.env.settings import LANE_CHOICE_BAND
    from sumo_rl_drive.policies.trained import policy_env

    for band in (None, 0.4):  # None: an agent file from before the field
        update: dict[str, Any] = {"action_frame": "lane-choice"}
        if band is not None:
            update["lane_choice_band"] = band
        agent = AGENT.model_copy(update=update)
        path = tmp_path / f"checkpoint-{band}.pt"
        shared = _shared(0, agent, obs=OBS_SIZE)
        save_checkpoint(path, shared, agent, OBS_SIZE, 2, PROGRESS, seed=9, worker_launches=())
        env = policy_env(read_checkpoint(path), ROUTES / "highway.yaml")
        assert env.lane_choice_band == (LANE_CHOICE_BAND if band is None else band)
        env.close()


def test_a_checkpoint_for_another_observation_size_does_not_build_an_env(tmp_path: Path) -> None:
    from sumo_rl_drive.policies.trained import policy_env

    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, _shared(0), AGENT, 3, 2, PROGRESS, seed=9, worker_launches=())
    with pytest.raises(CheckpointError, match=r"checkpoint.pt: made for obs/action sizes 3/2"):
        policy_env(read_checkpoint(path), ROUTES / "highway.yaml")


def test_non_finite_weights_are_refused_on_reading(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, _shared(0), AGENT, 3, 2, PROGRESS, seed=9, worker_launches=())
    payload = torch.load(path, weights_only=True)
    name = next(iter(payload["critic"]))
    payload["critic"][name][0] = float("nan")
    checkpoint_module.seal(payload)  # a NaN the digest agrees with: caught as non-finite
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match=f"non-finite weights in critic {name}"):
        read_checkpoint(path)


def test_flipped_bytes_in_the_weights_fail_the_digest(tmp_path: Path) -> None:
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, _shared(0), AGENT, 3, 2, PROGRESS, seed=9, worker_launches=())
    payload = torch.load(path, weights_only=True)
    name = next(iter(payload["actor"]))
    payload["actor"][name].view(-1)[0] += 1e-3  # still finite, still loads
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="do not match their digest"):
        read_checkpoint(path)
    del payload[checkpoint_module.DIGEST_KEY]  # a checkpoint from before digests: loads
    torch.save(payload, path)
    assert read_checkpoint(path).obs_size == 3
