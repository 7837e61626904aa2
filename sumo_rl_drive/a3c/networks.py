"""Separate actor and critic MLPs of the paper (Appendix): input -> 500 -> 500 -> output, ReLU.

The actor outputs, per action dimension, a mean ``(2/pi) * atan(z_mu)`` in (-1, 1) and a
variance ``softplus(z_var) + variance_offset`` (the Gaussian's sigma is its square root).
The critic outputs V(s) as a plain linear layer. With the agent's ``obs_normalization``
each network first normalises its input with its own :class:`ObsNorm` (both see the same
updates).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn
from torch.nn import functional as F

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.flat_params import flatten_parameters
from sumo_rl_drive.a3c.obs_norm import ObsNorm

# Output layers start with small weights so the first policy is centred (mean ~ 0) and the
# first value estimates are ~ 0, instead of whatever the default init happens to produce.
_OUTPUT_INIT_SCALE = 0.1


def _trunk(in_size: int, hidden_sizes: Sequence[int]) -> nn.Sequential:
    """Hidden ``Linear -> ReLU`` layers: ``in_size -> hidden_sizes[0] -> ... -> [-1]``."""
    layers: list[nn.Module] = []
    width = in_size
    for size in hidden_sizes:
        layers += [nn.Linear(width, size), nn.ReLU()]
        width = size
    return nn.Sequential(*layers)


def _head(in_size: int, out_size: int) -> nn.Linear:
    layer = nn.Linear(in_size, out_size)
    with torch.no_grad():
        layer.weight.mul_(_OUTPUT_INIT_SCALE)
        layer.bias.zero_()
    return layer


class Actor(nn.Module):
    """Gaussian policy: ``forward(obs (..., obs_size)) -> (mean, var)``, ``(..., action_size)``."""

    def __init__(
        self,
        obs_size: int,
        action_size: int,
        hidden_sizes: Sequence[int],
        variance_offset: float,
        obs_norm: bool = False,
    ) -> None:
        super().__init__()
        self.obs_size = obs_size
        self.action_size = action_size
        self.variance_offset = variance_offset
        self.obs_norm = ObsNorm(obs_size) if obs_norm else None
        self.trunk = _trunk(obs_size, hidden_sizes)
        self.mean_head = _head(hidden_sizes[-1], action_size)
        self.var_head = _head(hidden_sizes[-1], action_size)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(self.obs_norm(obs) if self.obs_norm is not None else obs)
        mean = (2.0 / math.pi) * torch.atan(self.mean_head(h))
        var = F.softplus(self.var_head(h)) + self.variance_offset
        return mean, var


class Critic(nn.Module):
    """State value. ``forward(obs: (..., obs_size)) -> V(s): (...)`` in return units."""

    def __init__(self, obs_size: int, hidden_sizes: Sequence[int], obs_norm: bool = False) -> None:
        super().__init__()
        self.obs_size = obs_size
        self.obs_norm = ObsNorm(obs_size) if obs_norm else None
        self.trunk = _trunk(obs_size, hidden_sizes)
        self.value_head = _head(hidden_sizes[-1], 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = self.obs_norm(obs) if self.obs_norm is not None else obs
        value: torch.Tensor = self.value_head(self.trunk(x))
        return value.squeeze(-1)


def build_models(obs_size: int, action_size: int, agent: AgentConfig) -> tuple[Actor, Critic]:
    """A fresh (actor, critic) pair for the given sizes and hyperparameters."""
    norm = agent.obs_normalization
    actor = Actor(obs_size, action_size, agent.hidden_sizes, agent.variance_offset, norm)
    if agent.initial_variance is not None:
        excess = agent.initial_variance - agent.variance_offset  # > 0 (validated)
        with torch.no_grad():  # softplus(b) = excess  <=>  b = log(exp(excess) - 1)
            actor.var_head.bias.fill_(math.log(math.expm1(excess)))
    critic = Critic(obs_size, agent.hidden_sizes, norm)
    flatten_parameters(actor)  # one tensor per net for the update's ops (flat_params.py)
    flatten_parameters(critic)
    return actor, critic


def gaussian(mean: torch.Tensor, var: torch.Tensor) -> torch.distributions.Normal:
    """The per-dimension Gaussian of (mean, variance); unvalidated, so NaN flows through."""
    return torch.distributions.Normal(mean, var.sqrt(), validate_args=False)
