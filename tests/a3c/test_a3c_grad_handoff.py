"""The gradient applied to the shared networks is the one the worker computed.

See docs/design.md, The A3C hand-off.
"""

from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.a3c.update import GradHandoff, a3c_update, copy_grads_to_shared, sync_local

AGENT = AgentConfig(
    hidden_sizes=(8,), entropy_beta=0.01, max_grad_norm=None, lr_actor=1e-2, lr_critic=1e-2
)


def aliasing_handoff(local: nn.Module, shared: nn.Module) -> None:
    """The common buggy hand-off: alias the local grad, but only while shared.grad is None."""
    for lp, sp in zip(local.parameters(), shared.parameters(), strict=True):
        if sp.grad is None:
            sp._grad = lp.grad


def _grad(p: torch.Tensor) -> torch.Tensor:
    if p.grad is None:
        raise AssertionError("a parameter has no gradient")
    return p.grad.clone()


def _shared(
    seed: int, agent: AgentConfig = AGENT
) -> tuple[SharedModels, list[list[list[torch.Tensor]]]]:
    """Shared networks whose optimizers record the gradient they apply at each step."""
    torch.manual_seed(seed)
    actor, critic = build_models(3, 2, agent)
    shared = SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=1e-2),
        SharedRMSprop(critic.parameters(), lr=1e-2),
    )
    applied: list[list[list[torch.Tensor]]] = [[], []]  # [actor, critic] per update
    for opt, log in ((shared.actor_opt, applied[0]), (shared.critic_opt, applied[1])):
        params = [p for g in opt.param_groups for p in g["params"]]

        def record(_opt: object, _a: object, _k: object, params=params, log=log) -> None:
            log.append([_grad(p) for p in params])

        opt.register_step_pre_hook(record)
    return shared, applied


def _run_updates(handoff: GradHandoff, updates: int = 3) -> tuple[list, list]:
    """Run worker updates; return (computed, applied) actor+critic grads per update."""
    shared, applied = _shared(0)
    actor, critic = build_models(3, 2, AGENT)
    g = torch.Generator().manual_seed(1)
    computed = []
    for _ in range(updates):
        sync_local(actor, shared.actor)
        sync_local(critic, shared.critic)
        obs = torch.randn(5, 3, generator=g)
        actions = torch.randn(5, 2, generator=g)
        rewards = torch.rand(5, generator=g).tolist()
        a3c_update(obs, actions, rewards, 0.7, actor, critic, shared, AGENT, handoff=handoff)
        computed.append([[_grad(p) for p in net.parameters()] for net in (actor, critic)])
    per_update = [[applied[0][i], applied[1][i]] for i in range(updates)]
    return computed, per_update


def _same(computed: list, applied: list) -> bool:
    return all(
        torch.equal(c, a)
        for cu, au in zip(computed, applied, strict=True)
        for cn, an in zip(cu, au, strict=True)
        for c, a in zip(cn, an, strict=True)
    )


def test_applied_gradient_equals_computed_over_consecutive_updates() -> None:
    computed, applied = _run_updates(copy_grads_to_shared)
    assert len(applied) == 3
    assert _same(computed, applied)
    assert not torch.equal(computed[0][0][0], computed[1][0][0])  # the updates differ


def test_the_aliasing_handoff_fails_the_same_check() -> None:
    computed, applied = _run_updates(aliasing_handoff)
    assert _same(computed[:1], applied[:1])  # the first update looks right ...
    assert not _same(computed[1:2], applied[1:2])  # ... the second applies stale grads
    assert torch.equal(applied[1][0][0], computed[0][0][0])  # stuck at the first one


def test_copy_never_aliases_and_clears_missing_grads() -> None:
    local, shared = nn.Linear(2, 2), nn.Linear(2, 2)
    local(torch.ones(2)).sum().backward()
    copy_grads_to_shared(local, shared)
    for lp, sp in zip(local.parameters(), shared.parameters(), strict=True):
        assert sp.grad is not None and lp.grad is not None
        assert sp.grad.data_ptr() != lp.grad.data_ptr()
        torch.testing.assert_close(sp.grad, lp.grad)
    local.zero_grad(set_to_none=True)
    copy_grads_to_shared(local, shared)
    assert all(p.grad is None for p in shared.parameters())


def test_policy_gradient_uses_the_unclipped_action_and_critic_the_td_error() -> None:
    agent = AgentConfig(hidden_sizes=(4,), entropy_beta=0.0, max_grad_norm=None, gamma=0.9)
    shared, applied = _shared(0, agent)
    torch.manual_seed(0)
    actor, critic = build_models(3, 2, agent)
    sync_local(actor, shared.actor)
    sync_local(critic, shared.critic)
    obs = torch.tensor([[0.1, -0.2, 0.3]])
    action = torch.tensor([[1.7, -0.4]])  # outside [-1, 1]: only the env sees it clipped
    a3c_update(obs, action, [0.5], 2.0, actor, critic, shared, agent)
    with torch.no_grad():
        mean, var = actor(obs)
        value = float(critic(obs)[0])
    ret = 0.5 + 0.9 * 2.0
    # d(-log N(a; mu, var) * A)/d mu = -(a - mu) / var * A, pushed through the mean head
    adv = ret - value
    dmu = -(action - mean) / var * adv
    dz = dmu * (2 / math.pi) / (1 + torch.tan(mean * math.pi / 2) ** 2)
    h = actor.trunk(obs).detach()
    torch.testing.assert_close(applied[0][0][-4], dz.T @ h)  # mean_head.weight
    torch.testing.assert_close(applied[1][0][-1], torch.tensor([-(ret - value)]))  # value bias


@pytest.mark.parametrize("norm", [0.01])
def test_gradients_are_clipped_per_network(norm: float) -> None:
    agent = AgentConfig(hidden_sizes=(8,), max_grad_norm=norm)
    shared, applied = _shared(0, agent)
    actor, critic = build_models(3, 2, agent)
    a3c_update(
        torch.randn(4, 3),
        torch.randn(4, 2),
        [1.0, 1.0, 1.0, 1.0],
        5.0,
        actor,
        critic,
        shared,
        agent,
    )
    for net_grads in (applied[0][0], applied[1][0]):
        total = torch.stack([(g**2).sum() for g in net_grads]).sum().sqrt()
        assert float(total) == pytest.approx(norm, rel=1e-4)
