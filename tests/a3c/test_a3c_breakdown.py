"""``step_breakdown``: the parts of a worker step add up to the step and nothing stays patched."""

from __future__ import annotations

import pytest
import torch
from helpers import ToyDriveEnv, make_toy_env

from sumo_rl_drive.a3c import worker
from sumo_rl_drive.a3c.acting import ActingView
from sumo_rl_drive.a3c.breakdown import PART_LABELS, step_breakdown
from sumo_rl_drive.a3c.checkpoint import fresh_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.errors import ConfigError


def test_the_parts_add_up_and_the_loop_is_left_as_it_was() -> None:
    def patched() -> tuple[object, ...]:
        return ToyDriveEnv.step, ActingView.__call__, worker.a3c_update, worker.sync_local

    originals = patched()
    r = step_breakdown(make_toy_env, AgentConfig(hidden_sizes=(16,)), steps=600)
    assert set(PART_LABELS) <= set(r)
    parts = [r[k] for k in PART_LABELS]
    assert all(v >= 0 for v in parts[:-1]), r  # "loop" is what the others leave
    assert sum(parts) == pytest.approx(r["total"], rel=1e-9)
    assert r["update"] > 0 and r["act"] > 0 and r["env_python"] > 0 and r["env_sim"] == 0
    assert r["steps_per_s"] > 0
    assert originals == (
        ToyDriveEnv.step,
        ActingView.__call__,
        worker.a3c_update,
        worker.sync_local,
    )


def test_it_starts_from_a_checkpoint_state(monkeypatch: pytest.MonkeyPatch) -> None:
    agent = AgentConfig(hidden_sizes=(16,))
    env = make_toy_env(0)
    obs_size, action_size = env.observation_space.shape[0], env.action_space.shape[0]  # type: ignore[index]
    ckpt = fresh_checkpoint(agent, obs_size, action_size, seed=123)
    seen: list[torch.Tensor] = []
    loop = worker._train_loop

    def spy(spec: object, shared: SharedModels, *rest: object) -> None:
        seen.append(next(shared.actor.parameters()).detach().clone())
        loop(spec, shared, *rest)  # type: ignore[arg-type]

    monkeypatch.setattr(worker, "_train_loop", spy)
    step_breakdown(make_toy_env, agent, steps=100, seed=5, checkpoint=ckpt)
    assert torch.equal(seen[0], ckpt.payload["actor"]["trunk.0.weight"])  # not seed 5's nets
    other = fresh_checkpoint(agent, obs_size + 1, action_size, seed=1)
    with pytest.raises(ConfigError, match="observation/action sizes"):
        step_breakdown(make_toy_env, agent, steps=100, checkpoint=other)
