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
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import NamedTuple

import torch
from torch import nn

from sumo_rl_drive.a3c.backprop import loss_gradients
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.flat_params import flat_grads, flat_view
from sumo_rl_drive.a3c.networks import Actor, Critic
from sumo_rl_drive.a3c.returns import n_step_returns
from sumo_rl_drive.a3c.shared_models import SharedModels

GradHandoff = Callable[[nn.Module, nn.Module], None]


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run the block with one torch thread, then restore the caller's count. For a process
    that acts or learns one sample at a time beside others: with torch's default threads,
    evaluation beside a training run took 9 ms per 500x500 forward pass (cProfile)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def set_learner_numerics() -> None:
    """For a process that updates the networks: one torch thread (the workers are the
    parallelism) and float32 denormals flushed to zero. RMSprop statistics of gradients
    that stop (dead units) decay into the denormal range, where every op on them is ~25x
    slower (69 % of the actor's, 75 % of the critic's in the shipped highway policy's
    checkpoint); flushed, they are 0, which changes no step (``eps`` is added to the root)."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)


def copy_grads_to_shared(local: nn.Module, shared: nn.Module) -> None:
    """Set ``shared``'s gradients to copies of ``local``'s (``None`` where local has none).

    Always copies, so the shared ``.grad`` never aliases a local tensor that the next
    update replaces (docs/design.md, "The A3C hand-off"). When both networks are flat
    (:mod:`.flat_params`), the shared gradients are views of one buffer of this process
    and the copy is one op.
    """
    local_params, shared_params = list(local.parameters()), list(shared.parameters())
    source = flat_view([p.grad for p in local_params])
    target = flat_grads(shared) if source is not None else None
    if source is not None and target is not None and target.shape == source.shape:
        target.copy_(source)
        return
    for lp, sp in zip(local_params, shared_params, strict=True):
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
    local_params, shared_params = list(local.parameters()), list(shared.parameters())
    target, source = flat_view(local_params), flat_view(shared_params)
    if target is not None and source is not None and target.shape == source.shape:
        target.copy_(source)
    else:
        for lp, sp in zip(local_params, shared_params, strict=True):
            lp.copy_(sp)
    for lb, sb in zip(local.buffers(), shared.buffers(), strict=True):
        lb.copy_(sb)


def clip_flat(grads: torch.Tensor, max_norm: float | None) -> float:
    """The L2 norm of the flat gradient ``grads``, before scaling it in place to
    ``max_norm`` (if set and exceeded; torch's ``clip_grad_norm_`` rule). Non-finite
    exactly when some element is: the check that an update is safe to apply."""
    norm = float(torch.linalg.vector_norm(grads))
    if max_norm is not None and math.isfinite(norm):
        coef = max_norm / (norm + 1e-6)
        if coef < 1.0:
            grads.mul_(coef)
    return norm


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
    handoff(actor, shared.actor)  # clipped already
    shared.actor_opt.step()
    handoff(critic, shared.critic)
    shared.critic_opt.step()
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
    returns = n_step_returns(rewards, bootstrap, agent.gamma)
    losses, actor_grads, critic_grads = loss_gradients(
        obs, actions, returns, actor, critic, agent.entropy_beta, agent.value_loss_coef
    )
    norms = (
        clip_flat(actor_grads, agent.max_grad_norm),
        clip_flat(critic_grads, agent.max_grad_norm),
    )
    if not all(math.isfinite(x) for x in (losses.policy_loss, losses.value_loss, *norms)):
        _dump_rollout(obs, actions, rewards, bootstrap, actor, critic)
        return UpdateStats(math.nan, math.nan, math.nan, *norms)
    return UpdateStats(
        losses.policy_loss, losses.value_loss, losses.entropy_mean, *norms, losses.value_mean
    )
