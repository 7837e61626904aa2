"""The backend seam without Ray: the parameter server's update rule is the shared-memory
path's, and the rollout loop runs the same on either link."""

from __future__ import annotations

import copy
import queue
from typing import Any

import pytest
import torch
from helpers import make_toy_env

from sumo_rl_drive.a3c.checkpoint import load_models_state, models_state
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.parameter_server import ParameterServer
from sumo_rl_drive.a3c.shared_models import SharedModels, build_shared_models
from sumo_rl_drive.a3c.update import rollout_gradients
from sumo_rl_drive.a3c.worker import Rollout, SharedMemoryLink, WorkerSpec

AGENT = AgentConfig(hidden_sizes=(16, 16), t_max=5, max_grad_norm=1.0, obs_normalization=True)
OBS, ACT = 4, 2


class _Counter:
    """A multiprocessing.Value stand-in for the step counter."""

    def __init__(self, value: int) -> None:
        class Raw:
            pass

        self.raw = Raw()
        self.raw.value = value  # type: ignore[attr-defined]

    def get_lock(self) -> Any:
        import threading

        return threading.Lock()

    def get_obj(self) -> Any:
        return self.raw


def shared_models(agent: AgentConfig, obs: int, act: int, seed: int = 0) -> SharedModels:
    """The trainer's models (the agent's learning rates, as the server builds them)."""
    return build_shared_models(agent, obs, act, seed)


def _rollout(seed: int) -> Rollout:
    g = torch.Generator().manual_seed(seed)
    return Rollout(torch.randn(5, OBS, generator=g), torch.randn(5, ACT, generator=g),
                   torch.rand(5, generator=g).tolist(), 0.3)  # fmt: skip


def _same_state(a: dict[str, Any], b: dict[str, Any]) -> None:
    for key in ("actor", "critic"):
        for name in a[key]:
            assert torch.equal(a[key][name], b[key][name]), f"{key}.{name}"
    for key in ("actor_optimizer", "critic_optimizer"):
        for pa, pb in zip(a[key]["state"].values(), b[key]["state"].values(), strict=True):
            assert torch.equal(pa["square_avg"], pb["square_avg"]), key


@pytest.mark.parametrize("rollouts", [1, 3])
def test_same_gradients_in_same_weights_out_as_the_shared_memory_path(rollouts: int) -> None:
    torch.manual_seed(0)
    mp_side = shared_models(AGENT, OBS, ACT)
    server = ParameterServer(AGENT, OBS, ACT, models_state(mp_side), 0, 1000)
    link = SharedMemoryLink(mp_side, _Counter(0), queue.Queue(), 1000)  # type: ignore[arg-type]
    for k in range(rollouts):
        rollout = _rollout(k)
        # the mp path: the worker's local nets, pulled from the shared ones, then push
        actor, critic = build_models(OBS, ACT, AGENT)
        link.pull(actor, critic)
        stats_mp = link.push(rollout, actor, critic, AGENT)
        # the parameter-server path: a worker computes the same gradients, the server applies
        actor2, critic2 = build_models(OBS, ACT, AGENT)
        weights = server.weights()
        actor2.load_state_dict(weights[0])
        critic2.load_state_dict(weights[1])
        stats_ps = rollout_gradients(*rollout, actor2, critic2, AGENT)
        grads = [[p.grad for p in net.parameters()] for net in (actor2, critic2)]
        server.apply(grads[0], grads[1], rollout.obs)
        assert stats_ps == stats_mp
    _same_state(models_state(mp_side), server.state())
    assert server.models.actor.obs_norm is not None
    assert float(server.models.actor.obs_norm.count) == 5 * rollouts


def test_a_skipped_update_still_counts_its_observations() -> None:
    torch.manual_seed(0)
    models = shared_models(AGENT, OBS, ACT)
    server = ParameterServer(AGENT, OBS, ACT, models_state(models), 0, 100)
    before = server.weights()
    server.apply(None, None, torch.ones(3, OBS))
    after = server.weights()
    assert server.models.critic.obs_norm is not None
    assert float(server.models.critic.obs_norm.count) == 3
    for name, t in before[0].items():
        if "obs_norm" not in name:
            assert torch.equal(t, after[0][name]), name


def test_steps_are_handed_out_once_up_to_the_budget() -> None:
    server = ParameterServer(AGENT, OBS, ACT, models_state(shared_models(AGENT, OBS, ACT)), 7, 20)
    assert server.reserve(5) == (8, 5)
    assert server.reserve(5) == (13, 5)
    assert server.reserve(5) == (18, 3)  # only 3 left
    assert server.reserve(5) == (21, 0)
    assert server.global_step() == 20


def test_non_finite_weights_are_reported() -> None:
    server = ParameterServer(AGENT, OBS, ACT, models_state(shared_models(AGENT, OBS, ACT)), 0, 9)
    assert server.finite()
    with torch.no_grad():
        next(server.models.critic.parameters())[0].fill_(float("nan"))
    assert not server.finite()


class _ServerLink:
    """A LearnerLink that calls a ParameterServer directly (what RayLink does remotely)."""

    def __init__(self, server: ParameterServer) -> None:
        self.server, self.sent = server, []  # type: ignore[var-annotated]

    def pull(self, actor: Any, critic: Any) -> None:
        w = self.server.weights()
        actor.load_state_dict(w[0])
        critic.load_state_dict(w[1])

    def reserve(self) -> int | None:
        first, count = self.server.reserve(1)
        return first if count else None

    def push(self, rollout: Rollout, actor: Any, critic: Any, agent: AgentConfig) -> Any:
        stats = rollout_gradients(*rollout, actor, critic, agent)
        grads = [[p.grad for p in net.parameters()] for net in (actor, critic)]
        self.server.apply(grads[0], grads[1], rollout.obs)
        return stats

    def send(self, message: Any) -> None:
        self.sent.append(message)


def test_one_worker_trains_alike_on_both_links() -> None:
    """The rollout loop on the shared-memory link and on a parameter server: the same
    episodes, the same final weights (one worker, so no interleaving)."""
    from sumo_rl_drive.a3c.worker import RolloutLoop

    torch.manual_seed(3)
    start = shared_models(AGENT, 3, 2)
    spec = WorkerSpec(0, 11, make_toy_env, AGENT, 3, 2, step_budget=300)
    # a copy laid out as the trainer's (flat; a deepcopy is not): the same one-pass step
    mp_models = shared_models(AGENT, 3, 2, seed=99)
    load_models_state(mp_models, models_state(start))
    q: queue.Queue[Any] = queue.Queue()
    with RolloutLoop(spec, SharedMemoryLink(mp_models, _Counter(0), q, 300)) as loop:  # type: ignore[arg-type]
        while loop.rollout():
            pass
    server = ParameterServer(AGENT, 3, 2, models_state(start), 0, 300)
    link = _ServerLink(server)
    with RolloutLoop(spec, link) as loop:
        while loop.rollout():
            pass
    mp_messages = [q.get() for _ in range(q.qsize())]
    assert [type(m).__name__ for m in mp_messages] == [type(m).__name__ for m in link.sent]
    returns = [getattr(m, "ret", None) for m in mp_messages]
    assert returns == [getattr(m, "ret", None) for m in link.sent]
    _same_state(models_state(mp_models), server.state())
    assert server.finite()


def test_backend_ray_without_the_extra_is_one_line(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import sys

    from sumo_rl_drive.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    code = main(["train", "--backend", "ray", "--steps", "10", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [
        "sumo-rl-drive: error: --backend ray: Ray is not installed; install the extra: "
        "pip install -e '.[ray]'"
    ]
    assert not (tmp_path / "r").exists()


def test_the_flat_wire_format_round_trips_and_updates_alike() -> None:
    from sumo_rl_drive.a3c.parameter_server import flatten_grads, load_flat

    models = shared_models(AGENT, OBS, ACT)
    by_lists = ParameterServer(AGENT, OBS, ACT, models_state(models), 0, 100)
    by_flat = ParameterServer(AGENT, OBS, ACT, models_state(models), 0, 100)
    actor, critic = build_models(OBS, ACT, AGENT)
    load_flat(actor, critic, by_flat.flat_weights())
    _same_state(
        {"actor": actor.state_dict(), "critic": critic.state_dict(),
         "actor_optimizer": {"state": {}}, "critic_optimizer": {"state": {}}},
        {**by_lists.state(), "actor_optimizer": {"state": {}}, "critic_optimizer": {"state": {}}},
    )  # fmt: skip
    rollout = _rollout(4)
    rollout_gradients(*rollout, actor, critic, AGENT)
    grads = [[p.grad for p in net.parameters()] for net in (actor, critic)]
    by_lists.apply(grads[0], grads[1], rollout.obs)
    weights, first, count = by_flat.push_flat(flatten_grads(actor, critic), rollout.obs.numpy(), 5)
    assert (first, count) == (1, 5)
    _same_state(by_lists.state(), by_flat.state())
    load_flat(actor, critic, weights)
    for name, t in by_lists.weights()[0].items():
        assert torch.equal(actor.state_dict()[name], t), name


@pytest.mark.parametrize("flat_net", [True, False])
@pytest.mark.parametrize("as_one_tensor", [True, False])
def test_gradients_are_set_alike_in_either_form_and_layout(
    flat_net: bool, as_one_tensor: bool
) -> None:
    from sumo_rl_drive.a3c.parameter_server import _set_grads

    torch.manual_seed(0)
    net, _ = build_models(OBS, ACT, AGENT)
    if not flat_net:
        net = copy.deepcopy(net)  # its parameters no longer views of one tensor
    wanted = [torch.randn_like(p) for p in net.parameters()]
    grads = torch.cat([g.reshape(-1) for g in wanted]) if as_one_tensor else list(wanted)
    _set_grads(net, grads)
    for p, g in zip(net.parameters(), wanted, strict=True):
        assert p.grad is not None and torch.equal(p.grad, g) and p.grad.data_ptr() != g.data_ptr()
    _set_grads(net, [None if i == 0 else g for i, g in enumerate(wanted)])  # a missing one
    assert next(net.parameters()).grad is None
