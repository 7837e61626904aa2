"""The actor, the critic and their optimizers in shared memory, built before any worker."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import Actor, Critic, build_models
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop


@dataclass
class SharedModels:
    """The networks and optimizers in shared memory, built by the trainer before any worker."""

    actor: Actor
    critic: Critic
    actor_opt: SharedRMSprop
    critic_opt: SharedRMSprop


def build_shared_models(
    agent: AgentConfig, obs_size: int, action_size: int, seed: int
) -> SharedModels:
    """Fresh networks (initialised from ``seed``) and optimizers, moved to shared memory."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        actor, critic = build_models(obs_size, action_size, agent)
    actor.share_memory()
    critic.share_memory()
    alpha, eps = agent.rmsprop_alpha, agent.rmsprop_eps
    return SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), agent.lr_actor, alpha, eps).share_memory(),
        SharedRMSprop(critic.parameters(), agent.lr_critic, alpha, eps).share_memory(),
    )
