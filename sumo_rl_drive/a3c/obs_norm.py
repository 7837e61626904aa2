"""Running mean/std normalisation of observations, held inside the networks.

:class:`ObsNorm` keeps the count, mean and sum of squared deviations of every observation
feature as buffers, so they live in the network's ``state_dict``: shared memory, the
workers' weight pulls, checkpoints and the evaluation policy all carry them without code
of their own. Workers merge each rollout's observations into the shared networks' copy
(Chan et al.'s parallel update); like the Hogwild weight updates, two workers merging at
once may lose one batch, which only slows the estimate.
"""

from __future__ import annotations

import torch
from torch import nn

NORM_CLIP_STD = 5.0
"""Normalised features are clipped to ±this [std]."""
EPS = 1e-8
"""Added to the variance before the square root (features that never varied stay 0)."""


class ObsNorm(nn.Module):
    """``forward(obs) = clip((obs - mean) / sqrt(var + EPS), ±NORM_CLIP_STD)``; identity until the
    first :meth:`update`."""

    count: torch.Tensor
    mean: torch.Tensor
    m2: torch.Tensor

    def __init__(self, size: int) -> None:
        super().__init__()
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(size, dtype=torch.float64))

    @property
    def var(self) -> torch.Tensor:
        """Population variance of what :meth:`update` has seen (1 before any update)."""
        n = float(self.count)
        return self.m2 / n if n > 0 else torch.ones_like(self.m2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if float(self.count) == 0.0:
            return obs
        mean = self.mean.to(obs.dtype)
        std = (self.var + EPS).sqrt().to(obs.dtype)
        return ((obs - mean) / std).clamp(-NORM_CLIP_STD, NORM_CLIP_STD)

    @torch.no_grad()
    def update(self, batch: torch.Tensor) -> None:
        """Merge a batch of observations ``(T, size)``; the new statistics are computed
        aside and copied in, so a reader sees old or new values, never intermediate ones."""
        b = batch.detach().to(torch.float64).reshape(-1, self.mean.numel())
        nb = b.shape[0]
        if nb == 0:
            return
        n = float(self.count)
        mean_b = b.mean(dim=0)
        m2_b = ((b - mean_b) ** 2).sum(dim=0)
        total = n + nb
        delta = mean_b - self.mean
        new_mean = self.mean + delta * (nb / total)
        new_m2 = self.m2 + m2_b + delta**2 * (n * nb / total)
        self.mean.copy_(new_mean)
        self.m2.copy_(new_m2)
        self.count.fill_(total)
