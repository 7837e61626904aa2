"""The workers' numpy acting path gives the torch actor's actions (float32 rounding)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers import shared_models

from sumo_rl_drive.a3c.acting import ActingView, ValueView
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.update import sync_local


def _torch_action(actor, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        mean, var = actor(torch.as_tensor(obs))
        return (mean + var.sqrt() * torch.as_tensor(z)).numpy()


def _numpy_action(view: ActingView, obs: np.ndarray, z: np.ndarray) -> np.ndarray:
    mean, var = view(obs)
    return mean + np.sqrt(var) * z


@pytest.mark.parametrize("obs_normalization", [False, True])
def test_same_actions_as_the_torch_actor_for_the_same_weights_noise_and_obs(
    obs_normalization: bool,
) -> None:
    agent = AgentConfig(hidden_sizes=(500, 500), obs_normalization=obs_normalization)
    shared = shared_models(agent, 54, 2)
    local, _ = build_models(54, 2, agent)
    view = ActingView(local)
    rng = np.random.default_rng(0)
    with torch.no_grad():  # trained-looking weights: large enough to saturate some units
        for p in shared.actor.parameters():
            p.add_(torch.as_tensor(rng.normal(0, 0.05, p.shape), dtype=torch.float32))
        shared.actor.var_head.bias.fill_(25.0)  # softplus above its linear threshold
        shared.actor.var_head.bias[1] = -3.0
    if shared.actor.obs_norm is not None:
        shared.actor.obs_norm.update(torch.as_tensor(rng.normal(0.3, 2.0, (40, 54))))
    sync_local(local, shared.actor)  # the worker's sync: the view must see the new weights
    view.refresh()
    worst = 0.0
    for _ in range(200):
        obs = rng.uniform(-5, 5, 54).astype(np.float32)
        z = rng.standard_normal(2).astype(np.float32)
        want, got = _torch_action(local, obs, z), _numpy_action(view, obs, z)
        assert got.dtype == np.float32 and got.shape == (2,)
        # relative to the action's size (|a| up to ~30 here, where a float32 step is 2e-6):
        # the BLAS may sum in another order on a busy machine (seen: 2.9e-6 at |a| ~ 20)
        worst = max(worst, float((np.abs(got - want) / np.maximum(1.0, np.abs(want))).max()))
    assert worst <= 2e-6, worst  # float32 rounding of a 500-wide sum, not a different action


def test_the_view_follows_the_weights_without_a_copy() -> None:
    agent = AgentConfig(hidden_sizes=(8,))
    actor, _ = build_models(3, 2, agent)
    view = ActingView(actor)
    obs = np.array([0.5, -0.2, 1.0], dtype=np.float32)
    before = view(obs)[0].copy()
    with torch.no_grad():
        actor.mean_head.bias.add_(1.0)  # in place, as sync_local does
    after = view(obs)[0]
    assert not np.allclose(before, after)
    np.testing.assert_allclose(after, _torch_action(actor, obs, np.zeros(2, np.float32)), 1e-6)


@pytest.mark.parametrize("obs_normalization", [False, True])
def test_the_value_view_gives_the_torch_critics_value(obs_normalization: bool) -> None:
    agent = AgentConfig(hidden_sizes=(500, 500), obs_normalization=obs_normalization)
    _, critic = build_models(54, 2, agent)
    rng = np.random.default_rng(1)
    with torch.no_grad():
        for p in critic.parameters():
            p.add_(torch.as_tensor(rng.normal(0, 0.05, p.shape), dtype=torch.float32))
    if critic.obs_norm is not None:
        critic.obs_norm.update(torch.as_tensor(rng.normal(0.3, 2.0, (40, 54))))
    view = ValueView(critic)
    for _ in range(50):
        obs = rng.uniform(-5, 5, 54).astype(np.float32)
        with torch.no_grad():
            want = float(critic(torch.as_tensor(obs)))
        assert view(obs) == pytest.approx(want, rel=1e-5, abs=1e-5)
