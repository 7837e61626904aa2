"""Networks with their parameters as views of one flat tensor, in this and other processes."""

from __future__ import annotations

import copy

import pytest
import torch
import torch.multiprocessing as mp
from torch import nn

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.flat_params import flat_view, flatten_parameters
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.update import set_learner_numerics, sync_local


def _net() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Linear(4, 2))


def test_flatten_keeps_values_names_and_order() -> None:
    net, ref = _net(), _net()
    flatten_parameters(net)
    assert list(net.state_dict()) == list(ref.state_dict())
    for p, q in zip(net.parameters(), ref.parameters(), strict=True):
        assert torch.equal(p, q) and p.requires_grad
    flat = flat_view(list(net.parameters()))
    assert flat is not None and flat.numel() == 26
    with torch.no_grad():
        flat.zero_()  # it is the parameters' memory
    assert all(float(p.detach().abs().sum()) == 0.0 for p in net.parameters())


def test_flat_view_refuses_what_is_not_one_block() -> None:
    net = _net()
    assert flat_view(list(net.parameters())) is None  # separate tensors
    flatten_parameters(net)
    params = list(net.parameters())
    assert flat_view(params[::-1]) is None  # out of order
    assert flat_view([params[0], params[2]]) is None  # a gap
    assert flat_view([params[0].t()]) is None  # not contiguous
    assert flat_view([params[0], None]) is None and flat_view([]) is None
    assert flat_view(list(copy.deepcopy(net).parameters())) is None  # deepcopy splits them


def test_build_models_nets_are_flat_and_sync_copies_all() -> None:
    agent = AgentConfig(hidden_sizes=(8, 8), obs_normalization=True)
    local, _ = build_models(5, 2, agent)
    shared, _ = build_models(5, 2, agent)
    assert flat_view(list(local.parameters())) is not None
    shared.obs_norm.update(torch.randn(10, 5))  # type: ignore[union-attr]
    sync_local(local, shared)
    for a, b in zip(local.state_dict().values(), shared.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def _child(net: nn.Module, out: mp.Queue) -> None:  # type: ignore[type-arg]
    flat = flat_view(list(net.parameters()))
    out.put(flat is not None)
    if flat is not None:
        with torch.no_grad():
            flat.add_(1.0)


@pytest.mark.slow
def test_shared_memory_and_a_spawned_process_keep_one_block() -> None:
    net = _net()
    flatten_parameters(net)
    net.share_memory()
    before = [p.detach().clone() for p in net.parameters()]
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    proc = ctx.Process(target=_child, args=(net, out))
    proc.start()
    assert out.get(timeout=60) is True  # still one block in the child
    proc.join(60)
    assert proc.exitcode == 0
    for p, b in zip(net.parameters(), before, strict=True):
        torch.testing.assert_close(p.detach(), b + 1.0)  # its writes reach the parent


def test_learner_numerics_flush_denormals() -> None:
    tiny = torch.finfo(torch.float32).tiny
    threads = torch.get_num_threads()
    try:
        set_learner_numerics()
        x = torch.full((4,), tiny) * 0.5  # would be a denormal
        assert float(x.abs().max()) == 0.0 and torch.get_num_threads() == 1
    finally:
        torch.set_flush_denormal(False)
        torch.set_num_threads(threads)
    assert float((torch.full((4,), tiny) * 0.5).max()) > 0.0  # back to IEEE
