"""The node-local exchange between a Ray worker and the parameter server, without Ray:
the file's two mappings share memory and outlive the file, an update through it (its
FIFOs waking the server's thread) equals one through the object store's wire format,
either side's going away is seen by the other, and the link takes it only on the
server's node."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sumo_rl_drive.a3c import ray_backend
from sumo_rl_drive.a3c.checkpoint import models_state
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.node_exchange import (
    ExchangeSizes,
    create_exchange,
    open_exchange,
    remove_exchange,
)
from sumo_rl_drive.a3c.node_signal import ExchangeClosed, WorkerSignal, fifo_paths
from sumo_rl_drive.a3c.parameter_server import ParameterServer, flatten_grads
from sumo_rl_drive.a3c.ray_backend import RayLink
from sumo_rl_drive.a3c.shared_models import build_shared_models
from sumo_rl_drive.a3c.update import rollout_gradients
from sumo_rl_drive.a3c.worker import Rollout

AGENT = AgentConfig(hidden_sizes=(8,), t_max=4, obs_normalization=True)
OBS, ACT = 3, 2
SIZES = ExchangeSizes(n_params=7, n_buffers=3, obs_len=8)


def test_both_mappings_share_memory_and_outlive_the_file(tmp_path: Path) -> None:
    made = create_exchange(SIZES, directory=tmp_path)
    assert made is not None
    path, worker_side = made
    server_side = open_exchange(path, SIZES)
    assert all(Path(f).is_fifo() for f in fifo_paths(path))
    remove_exchange(path)
    assert not any(Path(f).exists() for f in (path, *fifo_paths(path)))  # none left behind
    worker_side.grads[:] = np.arange(7)
    worker_side.obs[:] = 0.5
    server_side.params[1][:] = 2.0
    server_side.buffers[0][:] = 3.0
    server_side.done[0] += 1
    assert server_side.grads.tolist() == list(range(7)) and server_side.obs.tolist() == [0.5] * 8
    assert worker_side.params[1].tolist() == [2.0] * 7 and worker_side.params[0].tolist() == [0] * 7
    assert (
        worker_side.buffers[0].dtype == np.float64 and worker_side.buffers[0].tolist() == [3.0] * 3
    )
    assert int(worker_side.done[0]) == 1


def test_a_file_of_other_nets_and_no_shared_memory_are_told(tmp_path: Path) -> None:
    made = create_exchange(SIZES, directory=tmp_path)
    assert made is not None
    with pytest.raises(ValueError, match="the learner needs"):
        open_exchange(made[0], ExchangeSizes(8, 3, 8))
    assert create_exchange(SIZES, directory=tmp_path / "missing") is None  # object store


def _rollout(seed: int, n: int = 4) -> Rollout:
    g = torch.Generator().manual_seed(seed)
    return Rollout(torch.randn(n, OBS, generator=g), torch.randn(n, ACT, generator=g),
                   torch.rand(n, generator=g).tolist(), 0.3)  # fmt: skip


def _attached(server: ParameterServer, slot: int, directory: Path) -> tuple[str, Any, WorkerSignal]:
    """A worker's exchange, attached to ``server`` in the order the Ray link takes."""
    made = create_exchange(server.exchange_sizes(), directory=directory)
    assert made is not None
    path, ex = made
    signal = WorkerSignal(path)
    server.attach(slot, path)
    signal.connected()
    remove_exchange(path)
    return path, ex, signal


def _waits_until(condition: Any, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_an_update_through_the_exchange_equals_one_on_the_wire(tmp_path: Path) -> None:
    start = models_state(build_shared_models(AGENT, OBS, ACT, seed=0))
    by_wire = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    by_exchange = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    _, ex, signal = _attached(by_exchange, 0, tmp_path)
    actor, critic = build_models(OBS, ACT, AGENT)
    for k, n in enumerate((4, 2, 4)):  # a short rollout too: an episode's end
        rollout = _rollout(k, n)
        rollout_gradients(*rollout, actor, critic, AGENT)
        weights, *steps = by_wire.push_flat(flatten_grads(actor, critic), rollout.obs.numpy(), 4)
        flatten_grads(actor, critic, ex.grads)
        ex.obs[: rollout.obs.numel()] = rollout.obs.numpy().reshape(-1)
        ex.request[:] = (1, n, 4)
        signal.ring()  # the server's thread answers: no call
        signal.wait()
        turn, *exchange_steps = ex.reply.tolist()
        assert turn == k % 2 and int(ex.done[0]) == k + 1  # weight buffers in turn
        assert exchange_steps == steps
        assert np.array_equal(ex.params[turn], weights[0])
        assert np.array_equal(ex.buffers[turn], weights[1])  # the observation statistics
    a, b = by_wire.state(), by_exchange.state()
    for key in ("actor", "critic"):
        for name, t in a[key].items():
            assert torch.equal(t, b[key][name]), f"{key}.{name}"
    by_exchange.close()  # its thread ends, the worker's next wait is told
    signal.ring()
    with pytest.raises(ExchangeClosed):
        signal.wait()


def test_the_servers_thread_flushes_denormals_as_its_calls_do(tmp_path: Path) -> None:
    start = models_state(build_shared_models(AGENT, OBS, ACT, seed=0))
    by_wire = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    by_exchange = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    _, ex, signal = _attached(by_exchange, 0, tmp_path)
    # squares of 1e-20 are 1e-40: RMSprop statistics in float32's denormal range
    grads = np.full(ex.grads.size, 1e-20, dtype=np.float32)
    obs = np.zeros((AGENT.t_max, OBS), dtype=np.float32)
    by_wire.push_flat(grads, obs, 0)
    ex.grads[:], ex.obs[:] = grads, 0.0
    ex.request[:] = (1, AGENT.t_max, 0)
    signal.ring()
    signal.wait()
    for server in (by_wire, by_exchange):
        m = server.models
        for opt, net in ((m.actor_opt, m.actor), (m.critic_opt, m.critic)):
            for p in net.parameters():  # flushed to zero on either path
                assert not opt.state[p]["square_avg"].any()
    by_exchange.close()


def test_a_relaunched_worker_replaces_its_slots_exchange(tmp_path: Path) -> None:
    server = ParameterServer(AGENT, OBS, ACT, models_state(build_shared_models(AGENT, OBS, ACT, 0)),
                             0, 100)  # fmt: skip
    first, _, first_signal = _attached(server, 1, tmp_path)
    second, _, _ = _attached(server, 1, tmp_path)  # the slot's next launch
    assert server.push_exchange(second, False, 0, 4)[0] == 0
    with pytest.raises(KeyError):  # a call still queued from the dead launch
        server.push_exchange(first, False, 0, 4)
    first_signal.ring()
    with pytest.raises(ExchangeClosed, match="closed this worker's exchange"):
        first_signal.wait()  # its FIFOs are closed: no wait forever
    server.close()


def test_a_gone_worker_is_let_go_and_a_failed_update_is_told(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    server = ParameterServer(AGENT, OBS, ACT, models_state(build_shared_models(AGENT, OBS, ACT, 0)),
                             0, 100)  # fmt: skip
    gone, _, gone_signal = _attached(server, 0, tmp_path)
    bad, ex, bad_signal = _attached(server, 1, tmp_path)
    gone_signal.close()  # its process ended
    assert _waits_until(lambda: gone not in server._exchanges)
    ex.request[:] = (0, AGENT.t_max + 1, 4)  # more observations than a rollout holds
    bad_signal.ring()
    with pytest.raises(ExchangeClosed):
        bad_signal.wait()
    assert bad not in server._exchanges and server.global_step() == 0
    assert f"update from {bad} failed" in capfd.readouterr().err
    server.close()


class _Ref:
    def __init__(self, value: Any) -> None:
        self.value = value


class _Context:
    def __init__(self, node: str) -> None:
        self.node = node

    def get_node_id(self) -> str:
        return self.node


class _Method:
    def __init__(self, fn: Any) -> None:
        self.fn = fn
        self.calls: list[tuple[Any, ...]] = []

    def remote(self, *args: Any) -> _Ref:
        self.calls.append(args)
        return _Ref(self.fn(*args))


class _Server:
    """A parameter server called as an actor (run at once), on node ``server_node``."""

    def __init__(self, server: ParameterServer, server_node: str) -> None:
        for name in ("flat_weights", "reserve", "push_flat", "attach", "push_exchange"):
            setattr(self, name, _Method(getattr(server, name)))
        self.node_id = _Method(lambda: server_node)


def _fake_ray(node: str) -> Any:
    class FakeRay:
        @staticmethod
        def is_initialized() -> bool:
            return True

        @staticmethod
        def get_runtime_context() -> _Context:
            return _Context(node)

        @staticmethod
        def get(ref: _Ref) -> Any:
            return ref.value

        @staticmethod
        def wait(refs: list[_Ref], timeout: float = 0.0) -> tuple[list[_Ref], list[_Ref]]:
            return refs, []

        class exceptions:  # noqa: N801 -- ray.exceptions
            class RayTaskError(Exception):
                """A remote method raised."""

    return FakeRay


@pytest.mark.parametrize("worker_node", ["node-a", "node-b"])
def test_the_link_takes_the_exchange_on_the_servers_node_only(
    worker_node: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(ray_backend, "import_ray", lambda: _fake_ray(worker_node))
    made: list[str] = []

    def create_here(sizes: ExchangeSizes) -> Any:
        out = create_exchange(sizes, directory=tmp_path)
        made.append(out[0] if out else "")
        return out

    monkeypatch.setattr(ray_backend, "create_exchange", create_here)
    start = models_state(build_shared_models(AGENT, OBS, ACT, seed=0))
    server = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    reference = ParameterServer(AGENT, OBS, ACT, start, 0, 100)
    remote = _Server(server, "node-a")
    link = RayLink(remote, block=AGENT.t_max, worker=0)
    actor, critic = build_models(OBS, ACT, AGENT)
    same_node = worker_node == "node-a"
    for k in range(3):
        link.pull(actor, critic)
        assert link.reserve() is not None
        rollout = _rollout(k)
        link.push(rollout, actor, critic, AGENT)
        reference.push_flat(flatten_grads(actor, critic), rollout.obs.numpy(), 0)
    link.flush()  # the last update's answer (the server's thread may still be on it)
    link.pull(actor, critic)  # ... and its weights
    wanted = reference.flat_weights()[0]
    got = torch.cat([p.detach().reshape(-1) for net in (actor, critic) for p in net.parameters()])
    assert np.array_equal(got.numpy(), wanted)
    assert bool(made) == same_node and not any(Path(p).exists() for p in made if p)
    # on the server's node no update is a Ray call: the FIFOs wake the server's thread
    exchange_calls = remote.push_exchange.calls  # type: ignore[attr-defined]
    wire_calls = remote.push_flat.calls  # type: ignore[attr-defined]
    assert (len(exchange_calls), len(wire_calls)) == ((0, 0) if same_node else (0, 3))
    server.close()


def test_a_server_that_cannot_take_the_exchange_leaves_the_object_store(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    fake = _fake_ray("node-a")
    monkeypatch.setattr(ray_backend, "import_ray", lambda: fake)
    monkeypatch.setattr(ray_backend, "create_exchange",
                        lambda sizes: create_exchange(sizes, directory=tmp_path))  # fmt: skip
    start = models_state(build_shared_models(AGENT, OBS, ACT, seed=0))
    remote = _Server(ParameterServer(AGENT, OBS, ACT, start, 0, 100), "node-a")

    def refuse(*args: Any) -> _Ref:
        raise fake.exceptions.RayTaskError("OSError: [Errno 24] Too many open files")

    remote.attach.remote = refuse  # type: ignore[attr-defined]
    link = RayLink(remote, block=AGENT.t_max, worker=0)
    actor, critic = build_models(OBS, ACT, AGENT)
    link.pull(actor, critic)
    assert link.exchange is None and link.reserve() is not None
    link.push(_rollout(0), actor, critic, AGENT)
    link.flush()
    assert len(remote.push_flat.calls) == 1  # type: ignore[attr-defined]
    assert not list(tmp_path.iterdir())  # its exchange's files removed
