"""A network's parameters (and gradients) as views of one flat tensor.

The A3C update touches every parameter several times (gradient norm, hand-off copy, the
RMSprop step, the weight pull). On the paper's nets that is six tensors per network and
op, so torch's per-call dispatch costs as much as the arithmetic. With every parameter a
view of one contiguous tensor, each of those is one op on one tensor.
:func:`flatten_parameters` re-homes a fresh module's parameters so (``build_models`` does it
for every actor and critic); :func:`flat_view` finds the flat tensor again, in any process
(shared memory and pickling keep the views on one storage; ``copy.deepcopy`` does not, and
callers then take the per-tensor path).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import torch
from torch import nn


def flatten_parameters(module: nn.Module) -> None:
    """Make ``module``'s parameters views of one new contiguous tensor, in
    ``parameters()`` order, keeping their values (call before any optimizer is built)."""
    params = list(module.parameters())
    if not params:
        return
    flat = torch.cat([p.detach().reshape(-1) for p in params])
    offset = 0
    seen: set[int] = set()
    for sub in module.modules():  # the order of module.parameters()
        for name, p in list(sub._parameters.items()):
            if p is None or id(p) in seen:
                continue
            seen.add(id(p))
            n = p.numel()
            view = flat[offset : offset + n].view_as(p)
            sub._parameters[name] = nn.Parameter(view, requires_grad=p.requires_grad)
            offset += n


def flat_view(tensors: Sequence[torch.Tensor | None]) -> torch.Tensor | None:
    """One 1-D tensor over the memory of ``tensors`` if they lie back to back, in order, in
    one storage (contiguous, one dtype); else ``None``. Writing to it writes to them."""
    if not tensors or tensors[0] is None:
        return None
    first = tensors[0]
    storage_ptr = first.untyped_storage().data_ptr()
    end = first.storage_offset()
    for t in tensors:
        if (
            t is None
            or t.dtype != first.dtype
            or not t.is_contiguous()
            or t.untyped_storage().data_ptr() != storage_ptr
            or t.storage_offset() != end
        ):
            return None
        end += t.numel()
    start = first.storage_offset()
    return first.detach().as_strided((end - start,), (1,), start)


class GradBuffers:
    """Two flat gradient buffers per network, used in turn: each update gives the
    parameters new ``.grad`` tensors, as a backward after ``zero_grad()`` does (so a
    shared ``.grad`` that aliased the previous ones would keep stale values and be caught,
    docs/design.md "The A3C hand-off"), without allocating (and page-faulting) a
    parameter-sized buffer per update."""

    def __init__(self) -> None:
        self._buffers: weakref.WeakKeyDictionary[nn.Module, list[torch.Tensor]] = (
            weakref.WeakKeyDictionary()
        )

    def fresh(self, module: nn.Module) -> torch.Tensor:
        """Point every parameter's ``.grad`` at views of the buffer not used last time
        (uninitialised: the caller writes every element); returns that buffer."""
        params = list(module.parameters())
        pair = self._buffers.get(module)
        if pair is None:
            size = sum(p.numel() for p in params)
            pair = self._buffers[module] = [torch.empty(size) for _ in range(2)]
        pair.reverse()
        _point_grads(params, pair[0])
        return pair[0]


def flat_grads(module: nn.Module) -> torch.Tensor | None:
    """``module``'s gradients as one flat tensor, for a module with flat parameters: the
    ``.grad`` views it has, or (the first time) views of one new zeroed buffer that stays
    its gradient memory; ``None`` if its parameters are not flat."""
    params = list(module.parameters())
    if flat_view(params) is None:
        return None
    grads = flat_view([p.grad for p in params])
    if grads is None:
        grads = torch.zeros(sum(p.numel() for p in params), dtype=params[0].dtype)
        _point_grads(params, grads)
    return grads


def _point_grads(params: Sequence[torch.Tensor], flat: torch.Tensor) -> None:
    """Make each parameter's ``.grad`` the view of ``flat`` at its place, in order."""
    offset = 0
    for p in params:
        p.grad = flat[offset : offset + p.numel()].view_as(p)
        offset += p.numel()


def flat_copy(tensors: Sequence[torch.Tensor]) -> torch.Tensor:
    """``tensors`` as one 1-D tensor: a view if they are one block, else a concatenation."""
    view = flat_view(tensors)
    return view if view is not None else torch.cat([t.detach().reshape(-1) for t in tensors])
