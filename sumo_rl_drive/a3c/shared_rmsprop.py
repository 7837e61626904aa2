"""RMSprop whose statistics live in shared memory, for Hogwild updates from worker processes.

Update rule (non-centred, no momentum, no weight decay), identical to
``torch.optim.RMSprop(params, lr, alpha, eps)``::

    square_avg <- alpha * square_avg + (1 - alpha) * g^2
    param      <- param - lr * g / (sqrt(square_avg) + eps)

It does not check its results: the workers apply only finite gradients (the A3C update
checks their norm), for which every step stays finite, and the trainer checks the shared
weights every second and never saves non-finite ones.

The state (``square_avg`` per parameter, views of one flat tensor per group, and a
``step`` count) is created as tensors in ``__init__`` and moved to shared memory by
:meth:`SharedRMSprop.share_memory`, which the trainer calls before any worker starts;
every worker then steps the same statistics. The step count is a tensor (an int would
break ``torch.optim``'s state handling) and is only informational: the non-centred rule
has no bias correction. Workers update without a lock. When the parameters, their
gradients and the statistics are each one flat tensor (:mod:`.flat_params`:
``build_models`` nets and the A3C hand-off), a step is one pass of torch's fused
kernel over them (see ``_rmsprop``); otherwise five ops per parameter.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, cast

import numpy as np
import torch

from sumo_rl_drive.a3c.flat_params import flat_view


class SharedRMSprop(torch.optim.Optimizer):
    """RMSprop with shared-memory state. Build it on the shared model's parameters."""

    def __init__(
        self,
        params: Iterable[torch.nn.Parameter],
        lr: float,
        alpha: float = 0.99,
        eps: float = 0.1,
    ) -> None:
        if lr <= 0.0 or not 0.0 < alpha < 1.0 or eps <= 0.0:
            raise ValueError(
                f"SharedRMSprop: need lr > 0, 0 < alpha < 1, eps > 0; got {lr}, {alpha}, {eps}"
            )
        super().__init__(params, {"lr": lr, "alpha": alpha, "eps": eps})
        for group in self.param_groups:
            group_params = group["params"]
            flat = torch.zeros(sum(p.numel() for p in group_params))  # one tensor per group
            steps = torch.zeros(len(group_params))
            offset = 0
            for i, p in enumerate(group_params):
                state = self.state[p]
                state["step"] = steps[i]
                state["square_avg"] = flat[offset : offset + p.numel()].view_as(p)
                offset += p.numel()
        self._scratch: dict[int, torch.Tensor] = {}  # this process's step buffers (not pickled)
        # step_flat's views of the parameters, statistics and step counts (not pickled)
        self._flat: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None

    def share_memory(self) -> SharedRMSprop:
        """Move every state tensor to shared memory (call before the workers start)."""
        for group in self.param_groups:
            for p in group["params"]:
                for value in self.state[p].values():
                    if isinstance(value, torch.Tensor):
                        value.share_memory_()
        return self

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Copy the saved statistics INTO the existing (shared) tensors.

        Only the state is taken from ``state_dict``; ``lr``, ``alpha`` and ``eps`` stay the
        ones this optimizer was built with (the agent config of the run that resumes).

        Raises:
            ValueError: the saved state does not match these parameters.
        """
        saved = state_dict.get("state")
        groups = state_dict.get("param_groups")
        if not isinstance(saved, dict) or not isinstance(groups, list):
            raise ValueError("optimizer state: missing 'state' or 'param_groups'")
        ids = [i for group in groups for i in group.get("params", [])]
        params = [p for group in self.param_groups for p in group["params"]]
        if len(ids) != len(params):
            raise ValueError(f"optimizer state: {len(ids)} parameters saved, {len(params)} here")
        with torch.no_grad():
            for i, p in zip(ids, params, strict=True):
                entry = saved.get(i)
                if not isinstance(entry, dict):
                    raise ValueError(f"optimizer state: no entry for parameter {i}")
                for key in ("step", "square_avg"):
                    value = entry.get(key)
                    target = self.state[p][key]
                    if not isinstance(value, torch.Tensor) or value.shape != target.shape:
                        raise ValueError(
                            f"optimizer state: parameter {i} '{key}' should be a tensor of "
                            f"shape {tuple(target.shape)}"
                        )
                    target.copy_(value)

    @torch.no_grad()
    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        """One RMSprop update of every parameter that has a ``.grad``."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        for group in self.param_groups:
            lr, alpha, eps = group["lr"], group["alpha"], group["eps"]
            params = group["params"]
            states = [self.state[p] for p in params]
            flat_p, flat_g = flat_view(params), flat_view([p.grad for p in params])
            flat_s = flat_view([s["square_avg"] for s in states])
            steps = flat_view([s["step"] for s in states])
            if (
                flat_p is not None
                and flat_g is not None
                and flat_s is not None
                and steps is not None
            ):
                steps.add_(1.0)  # one op per pass instead of one per tensor
                _rmsprop(flat_p, flat_g, flat_s, lr, alpha, eps, self._scratch_for(flat_s))
                continue
            for p, s in zip(params, states, strict=True):
                if p.grad is not None:
                    s["step"].add_(1.0)
                    _rmsprop(p, p.grad, s["square_avg"], lr, alpha, eps)
        return loss

    @torch.no_grad()
    def step_flat(self, grad: torch.Tensor) -> bool:
        """:meth:`step` with every parameter's gradient given as one flat tensor, in
        ``parameters()`` order, instead of read from ``.grad`` (left as it is): no copy
        into ``.grad``, and the flat views of the parameters and statistics are found
        once, not at each step (a parameter server's thousands of steps a minute).

        Returns False (nothing done) unless there is one group, its parameters and
        statistics are flat (:mod:`.flat_params`) and ``grad`` is contiguous and of their
        dtype: the caller then takes :meth:`step`."""
        if len(self.param_groups) != 1:
            return False
        group = self.param_groups[0]
        params = group["params"]
        first = self.state[params[0]]["square_avg"]  # moved (share_memory): found anew
        if (
            self._flat is None
            or self._flat[0].data_ptr() != params[0].data_ptr()
            or self._flat[1].data_ptr() != first.data_ptr()
        ):
            views = (flat_view(params), flat_view([self.state[p]["square_avg"] for p in params]),
                     flat_view([self.state[p]["step"] for p in params]))  # fmt: skip
            if any(v is None for v in views):
                return False
            self._flat = cast(tuple[torch.Tensor, torch.Tensor, torch.Tensor], views)
        flat_p, flat_s, steps = self._flat
        if grad.shape != flat_p.shape:
            raise ValueError(f"step_flat: {grad.numel()} gradients for {flat_p.numel()} weights")
        if grad.dtype != flat_p.dtype or not grad.is_contiguous():
            return False  # the one-pass kernel reads contiguous memory of the weights' type
        steps.add_(1.0)
        scratch = self._scratch_for(flat_s)
        _rmsprop(flat_p, grad, flat_s, group["lr"], group["alpha"], group["eps"], scratch)
        return True

    def _scratch_for(self, flat_s: torch.Tensor) -> torch.Tensor:
        """The one-pass step's buffer for the flat statistics ``flat_s`` (keyed by their
        memory: one per group), made zeroed once and kept."""
        key = flat_s.data_ptr()
        scratch = self._scratch.get(key)
        if scratch is None or scratch.shape != flat_s.shape:
            scratch = self._scratch[key] = torch.zeros_like(flat_s)
        return scratch

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._scratch = {}
        self._flat = None


_NO_BIAS_CORRECTION = torch.tensor(1e9)
"""The step count handed to torch's fused Adam: ``1 - alpha ** 1e9`` is exactly 1."""
_fused = True  # whether torch's fused Adam kernel runs here (it needs torch >= 2.4 on a CPU)


def _rmsprop(
    param: torch.Tensor,
    grad: torch.Tensor,
    square_avg: torch.Tensor,
    lr: float,
    alpha: float,
    eps: float,
    scratch: torch.Tensor | None = None,
) -> None:
    """One step on one tensor (``scratch``: a zeroed buffer of its shape, kept between
    steps, for the one-pass kernel below).

    With a scratch buffer the step is torch's fused Adam kernel (one vectorised pass over
    the parameters, the gradient and the statistics instead of five) set to be this
    RMSprop: ``beta1 = 0`` makes its first moment the gradient itself (written into
    ``scratch``; ``0 * m + 1 * g`` is ``g`` exactly for a finite ``m``), ``beta2 = alpha``
    its second moment ``square_avg``, and a step count of 1e9 makes both bias
    corrections exactly 1. The result equals the five ops' up to float32 rounding
    (tests/a3c/test_a3c_shared_rmsprop.py). Where the kernel is missing, the five ops.
    """
    global _fused
    if _fused and scratch is not None:
        try:
            torch._fused_adam_(
                [param], [grad], [scratch], [square_avg], [], [_NO_BIAS_CORRECTION],
                lr=lr, beta1=0.0, beta2=alpha, weight_decay=0.0, eps=eps, amsgrad=False,
                maximize=False,
            )  # fmt: skip
            return
        except (AttributeError, NotImplementedError, RuntimeError):
            _fused = False  # an older torch: the ops below from now on
    square_avg.mul_(alpha).addcmul_(grad, grad, value=1.0 - alpha)
    # numpy's root: torch's takes a slow path on zeros (~12x; the statistics of inputs
    # and units whose gradient is always 0 are zeros, a third of them in trained nets)
    avg = torch.from_numpy(np.sqrt(square_avg.numpy()))
    param.addcdiv_(grad, avg.add_(eps), value=-lr)
