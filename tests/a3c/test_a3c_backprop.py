"""The hand-derived gradients of the A3C losses equal autograd's on the same losses."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from sumo_rl_drive.a3c.backprop import loss_gradients
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import Actor, Critic, build_models, gaussian
from sumo_rl_drive.a3c.returns import n_step_returns


def _autograd(
    obs: torch.Tensor,
    actions: torch.Tensor,
    returns: np.ndarray,
    actor: Actor,
    critic: Critic,
    beta: float,
    coef: float,
) -> tuple[list[float], list[torch.Tensor]]:
    """The losses as AgentConfig defines them, differentiated by autograd."""
    mean, var = actor(obs)
    dist = gaussian(mean, var)
    log_prob, entropy = dist.log_prob(actions).sum(-1), dist.entropy().sum(-1)
    values = critic(obs)
    ret = torch.as_tensor(returns, dtype=torch.float32)
    adv = torch.as_tensor(returns - values.detach().numpy(), dtype=torch.float32)
    policy_loss = -(log_prob * adv).sum() - beta * entropy.sum()
    value_loss = coef * (ret - values).pow(2).sum()
    actor.zero_grad()
    critic.zero_grad()
    (policy_loss + value_loss).backward()
    grads = [p.grad.clone() for net in (actor, critic) for p in net.parameters()]  # type: ignore[union-attr]
    losses = [float(x.detach()) for x in (policy_loss, value_loss, entropy.mean(), values.mean())]
    return losses, grads


@pytest.mark.parametrize(
    ("hidden", "obs_norm", "offset", "beta"),
    [((16,), False, 0.04, 1e-4), ((32, 24), False, 0.04, 0.05), ((16, 16, 8), True, 0.2, 0.01)],
)
def test_gradients_and_losses_equal_autograd(
    hidden: tuple[int, ...], obs_norm: bool, offset: float, beta: float
) -> None:
    agent = AgentConfig(hidden_sizes=hidden, obs_normalization=obs_norm, variance_offset=offset)
    torch.manual_seed(3)
    actor, critic = build_models(7, 2, agent)
    g = torch.Generator().manual_seed(4)
    obs = torch.randn(23, 7, generator=g) * 3
    if obs_norm:  # statistics from other data, so the normalisation is not the identity
        for net in (actor, critic):
            assert net.obs_norm is not None
            net.obs_norm.update(torch.randn(50, 7, generator=g) * 2 + 1)
    actions = torch.randn(23, 2, generator=g) * 1.5  # some outside [-1, 1], as sampled
    returns = n_step_returns(torch.rand(23, generator=g).tolist(), 0.7, 0.99)
    want_losses, want = _autograd(obs, actions, returns, actor, critic, beta, 0.5)
    losses, actor_flat, critic_flat = loss_gradients(
        obs, actions, returns, actor, critic, beta, 0.5
    )
    got = [p.grad for net in (actor, critic) for p in net.parameters()]
    for w, gr in zip(want, got, strict=True):
        assert gr is not None
        torch.testing.assert_close(gr, w, rtol=1e-4, atol=1e-5)
    assert list(losses) == pytest.approx(want_losses, rel=1e-5, abs=1e-5)
    # the returned flat tensors are the .grad memory
    assert torch.equal(actor_flat, torch.cat([p.grad.reshape(-1) for p in actor.parameters()]))  # type: ignore[union-attr]
    assert critic_flat.numel() == sum(p.numel() for p in critic.parameters())


def test_each_update_gives_new_grad_tensors() -> None:
    """As autograd after zero_grad(): a .grad kept from the last update is not overwritten."""
    actor, critic = build_models(3, 2, AgentConfig(hidden_sizes=(8,)))
    obs, actions = torch.randn(4, 3), torch.randn(4, 2)
    returns = n_step_returns([1.0, 0.0, 2.0, 1.0], 0.0, 0.9)
    loss_gradients(obs, actions, returns, actor, critic, 0.0, 0.5)
    first = next(actor.parameters()).grad
    assert first is not None
    kept = first.clone()
    loss_gradients(obs * 2, actions, returns, actor, critic, 0.0, 0.5)
    second = next(actor.parameters()).grad
    assert second is not None and second.data_ptr() != first.data_ptr()
    assert torch.equal(first, kept) and not torch.equal(second, kept)


def test_non_finite_input_gives_non_finite_losses() -> None:
    actor, critic = build_models(3, 2, AgentConfig(hidden_sizes=(8,)))
    obs = torch.tensor([[0.0, math.nan, 1.0]])
    losses, actor_flat, _ = loss_gradients(
        obs, torch.zeros(1, 2), np.array([1.0]), actor, critic, 0.0, 0.5
    )
    assert math.isnan(losses.policy_loss) and not bool(torch.isfinite(actor_flat).all())
