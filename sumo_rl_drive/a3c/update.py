"""One A3C update: the rollout's losses, their gradients, and the hand-off to the shared nets.

The gradients are computed on the worker's local copies of the networks and then copied
(never aliased, see :func:`copy_grads_to_shared`) into the shared networks, whose
SharedRMSprop optimizers take the step. An update whose losses or gradients are not
finite is skipped and its rollout saved for inspection.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from typing import NamedTuple

import torch
from torch import nn

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import Actor, Critic, gaussian
from sumo_rl_drive.a3c.returns import advantages, n_step_returns
from sumo_rl_drive.a3c.shared_models import SharedModels

GradHandoff = Callable[[nn.Module, nn.Module], None]


def copy_grads_to_shared(local: nn.Module, shared: nn.Module) -> None:
    """Set ``shared``'s gradients to copies of ``local``'s (``None`` where local has none).

    Always copies, so the shared ``.grad`` never aliases a local tensor that
    ``zero_grad(set_to_none=True)`` would later orphan (docs/design.md, "The A3C hand-off").
    """
    for lp, sp in zip(local.parameters(), shared.parameters(), strict=True):
        if lp.grad is None:
            sp.grad = None
        elif sp.grad is None or sp.grad.shape != lp.grad.shape:
            sp.grad = lp.grad.detach().clone()
        else:
            sp.grad.copy_(lp.grad)


@torch.no_grad()
def sync_local(local: nn.Module, shared: nn.Module) -> None:
    """Copy the shared weights (and buffers: observation statistics) into the local
    network, in place, so views of the local tensors (the acting path's) stay valid."""
    for lp, sp in zip(local.parameters(), shared.parameters(), strict=True):
        lp.copy_(sp)
    for lb, sb in zip(local.buffers(), shared.buffers(), strict=True):
        lb.copy_(sb)


def apply_gradients(
    local: nn.Module,
    shared: nn.Module,
    optimizer: torch.optim.Optimizer,
    max_grad_norm: float | None,
    handoff: GradHandoff = copy_grads_to_shared,
) -> None:
    """Clip ``local``'s gradient norm, hand the gradients to ``shared``, step ``optimizer``."""
    if max_grad_norm is not None:
        nn.utils.clip_grad_norm_(local.parameters(), max_grad_norm)
    handoff(local, shared)
    optimizer.step()


def grad_norm(model: nn.Module, max_norm: float | None) -> float:
    """The total L2 norm of ``model``'s gradients, before clipping them to ``max_norm`` in
    place (if set). Non-finite exactly when some gradient element is (the check that an
    update is safe to apply, one reduction instead of one per tensor)."""
    limit = math.inf if max_norm is None else max_norm  # inf: the gradients times 1.0
    return float(nn.utils.clip_grad_norm_(model.parameters(), limit))


_DUMPS_PER_PROCESS = 3  # rollouts saved for inspection; later skips are only counted
_skipped = 0  # non-finite updates skipped by this process


def _dump_rollout(
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: Sequence[float],
    bootstrap: float,
    actor: nn.Module,
    critic: nn.Module,
) -> None:
    """Save a rollout whose update was not finite, and say where on stderr (the first
    :data:`_DUMPS_PER_PROCESS` of a process; later ones are counted every 100)."""
    global _skipped
    _skipped += 1
    if _skipped > _DUMPS_PER_PROCESS:
        if _skipped % 100 == 0:
            print(
                f"a3c: {_skipped} non-finite updates skipped (pid {os.getpid()})", file=sys.stderr
            )
        return
    fd, path = tempfile.mkstemp(prefix="a3c-nonfinite-rollout-", suffix=".pt")
    os.close(fd)
    torch.save(
        {
            "obs": obs,
            "actions": actions,
            "rewards": list(rewards),
            "bootstrap": bootstrap,
            "actor": actor.state_dict(),
            "critic": critic.state_dict(),
        },
        path,
    )
    print(
        f"a3c: non-finite update skipped (pid {os.getpid()}); rollout saved to {path}",
        file=sys.stderr,
        flush=True,
    )


class UpdateStats(NamedTuple):
    """Losses of one update (sums over the rollout's steps; NaN when it was skipped as
    non-finite), the mean entropy per step, gradient norms and the mean value estimate."""

    policy_loss: float
    value_loss: float
    entropy: float
    actor_grad_norm: float = math.nan  # before clipping
    critic_grad_norm: float = math.nan
    value_mean: float = math.nan  # mean V(s) over the rollout's states


def a3c_update(
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: Sequence[float],
    bootstrap: float,
    actor: Actor,
    critic: Critic,
    shared: SharedModels,
    agent: AgentConfig,
    handoff: GradHandoff = copy_grads_to_shared,
) -> UpdateStats:
    """One A3C update from a rollout, applied to the shared networks.

    Args:
        obs: ``(T, obs_size)`` states ``s_0 .. s_{T-1}``.
        actions: ``(T, action_size)`` sampled, UNclipped actions (the log-prob is theirs).
        rewards: ``T`` rewards.
        bootstrap: ``V(s_T)``, or 0 if ``s_T`` is terminal.
    """
    stats = rollout_gradients(obs, actions, rewards, bootstrap, actor, critic, agent)
    if math.isnan(stats.policy_loss):
        return stats
    apply_gradients(actor, shared.actor, shared.actor_opt, None, handoff)  # clipped already
    apply_gradients(critic, shared.critic, shared.critic_opt, None, handoff)
    return stats


def rollout_gradients(
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: Sequence[float],
    bootstrap: float,
    actor: Actor,
    critic: Critic,
    agent: AgentConfig,
) -> UpdateStats:
    """The rollout's losses and their gradients on the local ``actor`` and ``critic``
    (``.grad``, clipped to ``agent.max_grad_norm``): :func:`a3c_update` without the
    hand-off. A non-finite update is dumped and its stats' losses are NaN (apply nothing)."""
    returns_np = n_step_returns(rewards, bootstrap, agent.gamma)
    mean, var = actor(obs)
    dist = gaussian(mean, var)
    log_prob = dist.log_prob(actions).sum(-1)
    entropy = dist.entropy().sum(-1)
    values = critic(obs)
    adv = torch.as_tensor(advantages(returns_np, values.detach().numpy()), dtype=torch.float32)
    returns = torch.as_tensor(returns_np, dtype=torch.float32)
    policy_loss = -(log_prob * adv).sum() - agent.entropy_beta * entropy.sum()
    value_loss = agent.value_loss_coef * (returns - values).pow(2).sum()
    actor.zero_grad()
    critic.zero_grad()
    policy_loss.backward()
    value_loss.backward()
    norms = (grad_norm(actor, agent.max_grad_norm), grad_norm(critic, agent.max_grad_norm))
    if not all(math.isfinite(x) for x in (policy_loss.item(), value_loss.item(), *norms)):
        _dump_rollout(obs, actions, rewards, bootstrap, actor, critic)
        return UpdateStats(math.nan, math.nan, math.nan, *norms)
    return UpdateStats(
        policy_loss.item(),
        value_loss.item(),
        entropy.detach().mean().item(),
        *norms,
        values.detach().mean().item(),
    )
