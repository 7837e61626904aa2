"""The workers' acting path: the actor's (and the bootstrap's critic) forward pass in
numpy, on views of their weights.

Acting runs once per env step and needs no gradients; torch's per-call dispatch costs
more than the arithmetic of three small layers on one observation (measured: 86 µs in
torch, ~20 µs here). :class:`ActingView` reads the local actor's parameters through numpy
views of the same memory, so :func:`~sumo_rl_drive.a3c.update.sync_local`'s in-place copy
refreshes them; call :meth:`ActingView.refresh` after each sync for the observation
normalisation. It gives the torch forward's mean and variance up to float32 rounding
(tests/a3c/test_a3c_acting.py); the update recomputes the log-probabilities of the taken
actions in its own forward pass, so the A3C update itself is unchanged. :class:`ValueView`
is the same for the critic's bootstrap value ``V(s_T)``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from sumo_rl_drive.a3c.networks import Actor, Critic
from sumo_rl_drive.a3c.obs_norm import EPS, NORM_CLIP_STD

_SOFTPLUS_THRESHOLD = 20.0  # torch's default: softplus(x) = x above it


class _NumpyTrunk:
    """A network's observation normalisation and hidden ReLU layers in numpy, on views of
    its weights; :meth:`refresh` re-reads the normalisation statistics."""

    def __init__(self, net: Actor | Critic) -> None:
        self._net = net
        linear = [m for m in net.trunk if isinstance(m, nn.Linear)]
        self._layers = [(_view(m.weight), _view(m.bias)) for m in linear]
        self._norm: tuple[np.ndarray, np.ndarray] | None = None
        self.refresh()

    def refresh(self) -> None:
        norm = self._net.obs_norm
        if norm is None or float(norm.count) == 0.0:
            self._norm = None
            return
        mean = norm.mean.numpy().astype(np.float32)
        std = np.sqrt(norm.var.numpy() + EPS).astype(np.float32)
        self._norm = (mean, std)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if self._norm is not None:
            mean, std = self._norm
            x = np.clip((x - mean) / std, -NORM_CLIP_STD, NORM_CLIP_STD)
        for w, b in self._layers:
            x = w @ x + b
            np.maximum(x, 0.0, out=x)
        return x


class ActingView:
    """``view(obs (obs_size,) float32) -> (mean, var)``, each ``(action_size,)`` float32."""

    def __init__(self, actor: Actor) -> None:
        self._trunk = _NumpyTrunk(actor)
        self._mean_w, self._mean_b = _view(actor.mean_head.weight), _view(actor.mean_head.bias)
        self._var_w, self._var_b = _view(actor.var_head.weight), _view(actor.var_head.bias)
        self._offset = np.float32(actor.variance_offset)

    def refresh(self) -> None:
        """Re-read the observation normalisation (its statistics change at every sync)."""
        self._trunk.refresh()

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = self._trunk(obs)
        z_mean = self._mean_w @ x + self._mean_b
        z_var = self._var_w @ x + self._var_b
        mean = np.float32(2.0 / math.pi) * np.arctan(z_mean)
        soft = np.where(z_var > _SOFTPLUS_THRESHOLD, z_var, np.log1p(np.exp(z_var)))
        return mean.astype(np.float32), (soft + self._offset).astype(np.float32)


class ValueView:
    """``view(obs (obs_size,) float32) -> V(s)``: the critic's forward pass in numpy, for
    the bootstrap value at the end of a rollout (once per rollout, where torch's dispatch
    of three small layers costs ~10x the arithmetic)."""

    def __init__(self, critic: Critic) -> None:
        self._trunk = _NumpyTrunk(critic)
        self._w, self._b = _view(critic.value_head.weight), _view(critic.value_head.bias)

    def refresh(self) -> None:
        """Re-read the observation normalisation (its statistics change at every sync)."""
        self._trunk.refresh()

    def __call__(self, obs: np.ndarray) -> float:
        return float((self._w @ self._trunk(obs) + self._b)[0])


def _view(param: torch.Tensor) -> np.ndarray:
    """A numpy array on the parameter's own memory (no copy)."""
    return param.detach().numpy()
