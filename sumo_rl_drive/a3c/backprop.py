"""The A3C losses' gradients for the actor and critic MLPs, derived by hand.

Autograd builds and walks a graph for every update; for two plain MLPs that bookkeeping
costs more than their matrix products (paper nets, 19-step rollout: ~2.9 ms with autograd,
~1.6 ms here). The losses are the ones :class:`~sumo_rl_drive.a3c.config.AgentConfig`
defines, over a rollout of ``T`` steps (sums, not means)::

    actor:  -sum_t log N(a_t; mu_t, var_t) * A_t  -  beta * sum_t H(N(mu_t, var_t))
    critic: c * sum_t (R_t - V(s_t))^2,   A_t = R_t - V(s_t)  (a constant for the actor)

with ``mu = (2/pi) atan(z_mu)`` and ``var = softplus(z_var) + offset`` per action
dimension. Their derivatives, per dimension (``d = a - mu``)::

    dL/dmu  = -A * d / var
    dL/dvar = -A * (d^2 / (2 var^2) - 1 / (2 var))  -  beta / (2 var)
    dmu/dz_mu = (2/pi) / (1 + z_mu^2),   dvar/dz_var = sigmoid(z_var)
    dL/dV   = -2 c (R - V)

then back through the heads and the ReLU layers. The result equals autograd's up to
float32 rounding (tests/a3c/test_a3c_backprop.py compares them); each parameter's
``.grad`` is a fresh view of one flat tensor per network (:mod:`.flat_params`).
"""

from __future__ import annotations

import math
from typing import NamedTuple, cast

import numpy as np
import torch
from torch import nn

from sumo_rl_drive.a3c.flat_params import GradBuffers
from sumo_rl_drive.a3c.networks import Actor, Critic
from sumo_rl_drive.a3c.returns import advantages

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_GRADS = GradBuffers()  # this process's


class Losses(NamedTuple):
    """The rollout's loss values (sums over its steps) and two diagnostics."""

    policy_loss: float
    value_loss: float
    entropy_mean: float  # per step
    value_mean: float  # mean V(s_t)


class _Trace(NamedTuple):
    """What a trunk's backward needs from its forward pass."""

    inputs: list[torch.Tensor]  # each hidden layer's input, then the last layer's output
    active: list[torch.Tensor]  # each hidden layer's ReLU mask (pre-activation > 0)


def _linears(net: Actor | Critic) -> list[nn.Linear]:
    return [m for m in net.trunk if isinstance(m, nn.Linear)]


def _trunk_forward(net: Actor | Critic, obs: torch.Tensor) -> _Trace:
    x = net.obs_norm(obs) if net.obs_norm is not None else obs
    inputs, active = [], []
    for layer in _linears(net):
        inputs.append(x)
        z = torch.addmm(layer.bias, x, layer.weight.t())
        active.append(z > 0)
        x = z.clamp_min_(0.0)
    inputs.append(x)
    return _Trace(inputs, active)


def _head(layer: nn.Linear, h: torch.Tensor) -> torch.Tensor:
    return torch.addmm(layer.bias, h, layer.weight.t())


def _backward(
    net: Actor | Critic, trace: _Trace, heads: list[tuple[nn.Linear, torch.Tensor]]
) -> torch.Tensor:
    """Write the gradients of every parameter of ``net`` (fresh ``.grad`` views), given
    each head's output gradient ``(T, out)``; returns the net's flat gradient."""
    flat = _GRADS.fresh(net)
    h = trace.inputs[-1]
    (first, first_grad), *others = heads
    _linear_grads(first, first_grad, h)
    dh = first_grad.mm(first.weight)
    for layer, grad_out in others:
        _linear_grads(layer, grad_out, h)
        dh.addmm_(grad_out, layer.weight)
    layers = _linears(net)
    for i in range(len(layers) - 1, -1, -1):
        dz = dh.mul_(trace.active[i])
        _linear_grads(layers[i], dz, trace.inputs[i])
        if i > 0:
            dh = dz.mm(layers[i].weight)
    return flat


def _linear_grads(layer: nn.Linear, grad_out: torch.Tensor, x: torch.Tensor) -> None:
    """``y = x W^T + b``: ``dW = grad_out^T x``, ``db = sum_t grad_out``, into their grads."""
    torch.mm(grad_out.t(), x, out=cast(torch.Tensor, layer.weight.grad))
    torch.sum(grad_out, 0, out=cast(torch.Tensor, layer.bias.grad))


@torch.no_grad()
def loss_gradients(
    obs: torch.Tensor,
    actions: torch.Tensor,
    returns: np.ndarray,
    actor: Actor,
    critic: Critic,
    entropy_beta: float,
    value_loss_coef: float,
) -> tuple[Losses, torch.Tensor, torch.Tensor]:
    """The losses of one rollout and, as every parameter's new ``.grad``, their gradients.

    Args:
        obs: ``(T, obs_size)`` float32 states ``s_0 .. s_{T-1}``.
        actions: ``(T, action_size)`` float32 sampled, unclipped actions.
        returns: ``(T,)`` n-step returns ``R_t``.

    Returns:
        The loss values, and the actor's and the critic's flat gradients (views of which
        are the parameters' ``.grad``).
    """
    a_trace, c_trace = _trunk_forward(actor, obs), _trunk_forward(critic, obs)
    h = a_trace.inputs[-1]
    z_mu, z_var = _head(actor.mean_head, h), _head(actor.var_head, h)
    value = _head(critic.value_head, c_trace.inputs[-1]).squeeze(-1)
    mu = (2.0 / math.pi) * torch.atan(z_mu)
    var = nn.functional.softplus(z_var) + actor.variance_offset
    adv_np = advantages(returns, value.numpy())
    adv = torch.as_tensor(adv_np, dtype=torch.float32).unsqueeze(-1)
    ret = torch.as_tensor(returns, dtype=torch.float32)

    d = actions - mu
    log_sigma = 0.5 * torch.log(var)
    log_prob = (-(d * d) / (2.0 * var) - log_sigma - _HALF_LOG_2PI).sum(-1)
    entropy = (0.5 + _HALF_LOG_2PI + log_sigma).sum(-1)
    td = ret - value
    losses = Losses(
        float(-(log_prob * adv.squeeze(-1)).sum() - entropy_beta * entropy.sum()),
        float(value_loss_coef * (td * td).sum()),
        float(entropy.mean()),
        float(value.mean()),
    )

    inv_var = 1.0 / var
    g_mu = -adv * d * inv_var
    g_var = -adv * (0.5 * d * d * inv_var - 0.5) * inv_var - (0.5 * entropy_beta) * inv_var
    g_z_mu = g_mu * (2.0 / math.pi) / (1.0 + z_mu * z_mu)
    g_z_var = g_var * torch.sigmoid(z_var)
    actor_flat = _backward(actor, a_trace, [(actor.mean_head, g_z_mu), (actor.var_head, g_z_var)])
    g_value = (-2.0 * value_loss_coef) * td.unsqueeze(-1)
    critic_flat = _backward(critic, c_trace, [(critic.value_head, g_value)])
    return losses, actor_flat, critic_flat
