"""Actor/critic shapes and the paper's output transforms, checked against hand formulas."""

from __future__ import annotations

import math

import torch
from torch.nn import functional as F

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models, gaussian


def test_layout_is_input_500_500_output_relu() -> None:
    actor, critic = build_models(7, 2, AgentConfig())
    linears = [m for m in actor.trunk if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(7, 500), (500, 500)]
    assert sum(isinstance(m, torch.nn.ReLU) for m in actor.trunk) == 2
    assert actor.mean_head.out_features == 2 and actor.var_head.out_features == 2
    assert critic.value_head.out_features == 1
    assert not set(map(id, actor.parameters())) & set(map(id, critic.parameters()))


def test_mean_is_scaled_arctan_and_variance_is_softplus_plus_offset() -> None:
    torch.manual_seed(0)
    actor, critic = build_models(3, 2, AgentConfig(hidden_sizes=(8,), variance_offset=0.04))
    with torch.no_grad():
        actor.mean_head.weight.mul_(1000.0)  # drive the mean towards its bounds
        obs = torch.randn(64, 3)
        mean, var = actor(obs)
        h = actor.trunk(obs)
    torch.testing.assert_close(mean, (2 / math.pi) * torch.atan(actor.mean_head(h)))
    torch.testing.assert_close(var, F.softplus(actor.var_head(h)) + 0.04)
    assert mean.shape == var.shape == (64, 2)
    assert bool((mean.abs() < 1).all()) and float(mean.abs().max()) > 0.95
    assert bool((var > 0.04).all())
    with torch.no_grad():
        assert critic(obs).shape == (64,)
        assert critic(obs[0]).shape == ()


def test_gaussian_sigma_is_sqrt_variance() -> None:
    dist = gaussian(torch.tensor([0.1]), torch.tensor([0.25]))
    assert float(dist.stddev) == 0.5
    expected = -0.5 * math.log(2 * math.pi * 0.25) - (0.6 - 0.1) ** 2 / (2 * 0.25)
    assert float(dist.log_prob(torch.tensor([0.6]))) == torch.tensor(expected).item()


def test_initial_variance_sets_the_fresh_policys_variance() -> None:
    torch.manual_seed(0)
    actor, _ = build_models(54, 2, AgentConfig(initial_variance=0.09))
    _, var = actor(torch.randn(64, 54))
    # the head's weights start at 0.1x the default init, so var stays near its bias value
    assert torch.allclose(var, torch.full_like(var, 0.09), atol=0.01)
    _, default_var = build_models(54, 2, AgentConfig())[0](torch.randn(64, 54))
    assert torch.allclose(default_var, torch.full_like(var, F.softplus(torch.tensor(0.0)) + 0.04),
                          atol=0.05)  # fmt: skip


def test_initial_variance_must_exceed_the_offset() -> None:
    import pytest
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="must exceed variance_offset"):
        AgentConfig(initial_variance=0.04)
