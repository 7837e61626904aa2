"""SharedRMSprop equals torch.optim.RMSprop and keeps its statistics in shared memory."""

from __future__ import annotations

import pytest
import torch
import torch.multiprocessing as mp

from sumo_rl_drive.a3c import shared_rmsprop
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop

LR, ALPHA, EPS = 1e-2, 0.99, 0.1


def _params(seed: int) -> list[torch.nn.Parameter]:
    g = torch.Generator().manual_seed(seed)
    return [
        torch.nn.Parameter(torch.randn(4, 3, generator=g)),
        torch.nn.Parameter(torch.randn(3, generator=g)),
    ]


def _flat(tensors: list[torch.Tensor]) -> list[torch.Tensor]:
    """Copies of ``tensors`` as views of one flat tensor (the layout of build_models' nets)."""
    flat = torch.cat([t.detach().reshape(-1) for t in tensors])
    sizes = [t.numel() for t in tensors]
    return [v.view_as(t) for v, t in zip(torch.split(flat, sizes), tensors, strict=True)]


def _grads(seed: int, steps: int) -> list[list[torch.Tensor]]:
    g = torch.Generator().manual_seed(seed)
    return [[torch.randn(4, 3, generator=g) * 3, torch.randn(3, generator=g)] for _ in range(steps)]


@pytest.mark.parametrize("steps", [1, 5])
@pytest.mark.parametrize("flat", [False, True])
def test_matches_torch_rmsprop(steps: int, flat: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    ours, ref = _params(0), _params(0)
    if flat:  # parameters and gradients each one flat tensor: one update op per pass
        ours = [torch.nn.Parameter(v) for v in _flat(ours)]
    opt = SharedRMSprop(ours, lr=LR, alpha=ALPHA, eps=EPS).share_memory()
    ref_opt = torch.optim.RMSprop(ref, lr=LR, alpha=ALPHA, eps=EPS, foreach=False)
    calls = []
    inner = shared_rmsprop._rmsprop
    monkeypatch.setattr(shared_rmsprop, "_rmsprop", lambda *a: calls.append(1) or inner(*a))
    for grads in _grads(1, steps):
        for p, g in zip(ours, _flat(grads) if flat else [g.clone() for g in grads], strict=True):
            p.grad = g
        for q, g in zip(ref, grads, strict=True):
            q.grad = g.clone()
        opt.step()
        ref_opt.step()
    assert len(calls) == steps * (1 if flat else len(ours))
    assert len(opt._scratch) == (1 if flat else 0)  # one root buffer, reused every step
    for p, q in zip(ours, ref, strict=True):
        torch.testing.assert_close(p.detach(), q.detach(), rtol=1e-6, atol=1e-7)
        torch.testing.assert_close(opt.state[p]["square_avg"], ref_opt.state[q]["square_avg"])
        assert float(opt.state[p]["step"]) == float(ref_opt.state[q]["step"]) == steps
    assert not torch.equal(ours[0].detach(), _params(0)[0].detach())  # it did move


def test_state_exists_before_any_step_and_is_shared() -> None:
    params = _params(0)
    opt = SharedRMSprop(params, lr=LR).share_memory()
    for p in params:
        state = opt.state[p]
        assert isinstance(state["step"], torch.Tensor)
        assert state["square_avg"].is_shared() and state["step"].is_shared()
        assert state["square_avg"].shape == p.shape


def test_load_state_dict_copies_into_the_shared_tensors() -> None:
    src_params = _params(0)
    src = SharedRMSprop(src_params, lr=LR)
    for p, g in zip(src_params, _grads(2, 1)[0], strict=True):
        p.grad = g
    src.step()
    dst_params = _params(0)
    dst = SharedRMSprop(dst_params, lr=0.5).share_memory()
    before = [dst.state[p]["square_avg"] for p in dst_params]
    dst.load_state_dict(src.state_dict())
    for p, q, tensor in zip(dst_params, src_params, before, strict=True):
        assert dst.state[p]["square_avg"] is tensor and tensor.is_shared()
        torch.testing.assert_close(tensor, src.state[q]["square_avg"])
    assert dst.param_groups[0]["lr"] == 0.5  # hyperparameters stay this optimizer's
    with pytest.raises(ValueError, match="parameters saved"):
        SharedRMSprop(dst_params[:1], lr=LR).load_state_dict(src.state_dict())


def test_rejects_bad_hyperparameters() -> None:
    with pytest.raises(ValueError):
        SharedRMSprop(_params(0), lr=0.0)


def _child_step(
    params: list[torch.nn.Parameter], opt: SharedRMSprop, grads: list[torch.Tensor]
) -> None:
    for p, g in zip(params, grads, strict=True):
        p.grad = g
    opt.step()


@pytest.mark.slow
def test_a_step_in_a_spawned_process_updates_parent_params_and_state() -> None:
    params = _params(0)
    for p in params:
        p.share_memory_()
    opt = SharedRMSprop(params, lr=LR, alpha=ALPHA, eps=EPS).share_memory()
    grads = _grads(3, 1)[0]
    ctx = mp.get_context("spawn")
    proc = ctx.Process(target=_child_step, args=(params, opt, grads))
    proc.start()
    proc.join(60)
    assert proc.exitcode == 0
    ref = _params(0)
    ref_opt = torch.optim.RMSprop(ref, lr=LR, alpha=ALPHA, eps=EPS, foreach=False)
    for q, g in zip(ref, grads, strict=True):
        q.grad = g.clone()
    ref_opt.step()
    for p, q in zip(params, ref, strict=True):
        torch.testing.assert_close(p.detach(), q.detach())
        torch.testing.assert_close(opt.state[p]["square_avg"], ref_opt.state[q]["square_avg"])
        assert float(opt.state[p]["step"]) == 1.0


def _five_ops(p: torch.Tensor, g: torch.Tensor, s: torch.Tensor) -> None:
    """The step in five torch ops, as SharedRMSprop took it before the fused kernel."""
    s.mul_(ALPHA).addcmul_(g, g, value=1.0 - ALPHA)
    p.addcdiv_(g, s.sqrt().add_(EPS), value=-LR)


@pytest.mark.parametrize("flush_denormal", [False, True])
def test_the_one_pass_step_equals_the_five_ops(flush_denormal: bool) -> None:
    gen = torch.Generator().manual_seed(0)
    n = 10_007  # not a multiple of any vector width: the kernel's tail too
    p_ref = torch.randn(n, generator=gen)
    s_ref = torch.zeros(n)
    p, s, scratch = p_ref.clone(), s_ref.clone(), torch.zeros(n)
    torch.set_flush_denormal(flush_denormal)  # as in a learner process
    try:
        for step in range(30):
            scale = 10.0 ** (-25 + step % 28)  # down to squares in the denormal range
            g = torch.randn(n, generator=gen) * scale
            g[torch.rand(n, generator=gen) < 0.2] = 0.0  # dead units: statistics of 0
            _five_ops(p_ref, g, s_ref)
            shared_rmsprop._rmsprop(p, g, s, LR, ALPHA, EPS, scratch)
            # (at the edge of the denormal range one order of the products flushes where
            # the other does not: 1e-37 apart, nothing beside eps = 0.1)
            torch.testing.assert_close(s, s_ref, rtol=3e-7, atol=1e-37, msg=f"step {step}")
            torch.testing.assert_close(p, p_ref, rtol=1e-6, atol=1e-7, msg=f"step {step}")
            assert torch.equal(scratch, g)  # the first moment is the gradient itself
    finally:
        torch.set_flush_denormal(False)
    assert shared_rmsprop._fused  # the fused kernel ran (torch >= 2.4 on a CPU)
    assert not torch.equal(p, torch.randn(n, generator=torch.Generator().manual_seed(0)))


def test_without_the_fused_kernel_the_five_ops_step(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(*args: object, **kwargs: object) -> None:
        raise NotImplementedError("no fused Adam here")

    monkeypatch.setattr(torch, "_fused_adam_", missing)
    monkeypatch.setattr(shared_rmsprop, "_fused", True)
    ours, ref = _params(0), _params(0)
    ours = [torch.nn.Parameter(v) for v in _flat(ours)]
    opt = SharedRMSprop(ours, lr=LR, alpha=ALPHA, eps=EPS)
    ref_opt = torch.optim.RMSprop(ref, lr=LR, alpha=ALPHA, eps=EPS, foreach=False)
    for grads in _grads(1, 3):
        for p, g in zip(ours, _flat(grads), strict=True):
            p.grad = g
        for q, g in zip(ref, grads, strict=True):
            q.grad = g.clone()
        opt.step()
        ref_opt.step()
    assert not shared_rmsprop._fused
    for p, q in zip(ours, ref, strict=True):
        torch.testing.assert_close(p.detach(), q.detach(), rtol=1e-6, atol=1e-7)


def test_a_step_on_one_flat_gradient_equals_a_step_on_grad() -> None:
    by_grad = [torch.nn.Parameter(v) for v in _flat(_params(0))]
    by_flat = [torch.nn.Parameter(v) for v in _flat(_params(0))]
    opt = SharedRMSprop(by_grad, lr=LR, alpha=ALPHA, eps=EPS)
    flat_opt = SharedRMSprop(by_flat, lr=LR, alpha=ALPHA, eps=EPS)
    for k, grads in enumerate(_grads(1, 4)):
        if k == 2:  # statistics moved to shared memory between steps: found anew
            flat_opt.share_memory()
        for p, g in zip(by_grad, _flat(grads), strict=True):
            p.grad = g
        opt.step()
        assert flat_opt.step_flat(torch.cat([g.reshape(-1) for g in grads]))
    for p, q in zip(by_grad, by_flat, strict=True):
        assert torch.equal(p.detach(), q.detach())  # bit for bit
        assert torch.equal(opt.state[p]["square_avg"], flat_opt.state[q]["square_avg"])
        assert float(flat_opt.state[q]["step"]) == 4 and q.grad is None  # .grad untouched
    with pytest.raises(ValueError, match="step_flat: 14 gradients for 15 weights"):
        flat_opt.step_flat(torch.zeros(14))
    # a gradient the one-pass kernel cannot read as it is: not done, the caller copies it
    before = [q.detach().clone() for q in by_flat]
    assert not flat_opt.step_flat(torch.zeros(30)[::2])  # not contiguous
    assert not flat_opt.step_flat(torch.zeros(15, dtype=torch.float64))
    assert all(torch.equal(q.detach(), b) for q, b in zip(by_flat, before, strict=True))
    assert shared_rmsprop._fused  # (the kernel never saw them: it stays in use)
    # parameters that are not views of one tensor: not done, the caller steps on .grad
    apart = _params(0)
    assert not SharedRMSprop(apart, lr=LR).step_flat(torch.zeros(15))
    assert torch.equal(apart[0].detach(), _params(0)[0].detach())
