"""The Ray link's weight timing, without Ray: a rollout acts on and is differentiated on
the weights it started with, even when new weights arrive while it runs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import torch

from sumo_rl_drive.a3c import ray_backend
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.ray_backend import RayLink
from sumo_rl_drive.a3c.worker import Rollout

AGENT = AgentConfig(hidden_sizes=(8,))


@dataclass
class _Future:
    value: Any
    ready: bool = True


class _FakeRay:
    @staticmethod
    def is_initialized() -> bool:  # no node: the object-store path
        return False

    @staticmethod
    def get(future: _Future) -> Any:
        return future.value

    @staticmethod
    def wait(futures: list[_Future], timeout: float = 0.0) -> tuple[list[_Future], list[Any]]:
        return [f for f in futures if f.ready], [f for f in futures if not f.ready]


class _Method:
    def __init__(self, result: Any) -> None:
        self.result = result
        self.calls: list[tuple[Any, ...]] = []

    def remote(self, *args: Any) -> _Future:
        self.calls.append(args)
        return self.result(*args) if callable(self.result) else _Future(self.result)


def _weights(n: int, value: float) -> tuple[np.ndarray, np.ndarray]:
    return np.full(n, value, dtype=np.float32), np.zeros(0)


def test_weights_that_arrive_mid_rollout_wait_for_the_next_pull(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(ray_backend, "import_ray", lambda: _FakeRay)
    actor, critic = build_models(3, 2, AGENT)
    n = sum(p.numel() for net in (actor, critic) for p in net.parameters())
    in_flight = _Future((_weights(n, 0.02), 4, 3), ready=False)  # the first push's answer
    server = type("Server", (), {})()
    server.flat_weights = _Method(_weights(n, 0.01))
    server.reserve = _Method((1, 3))
    server.push_flat = _Method(lambda *a: in_flight)
    link = RayLink(server, block=3)

    def first_weight() -> float:
        return float(next(actor.parameters()).detach().reshape(-1)[0])

    link.pull(actor, critic)
    assert first_weight() == pytest.approx(0.01)
    assert link.reserve() == 1
    rollout = Rollout(torch.randn(1, 3), torch.randn(1, 2), [1.0], 0.0)
    link.push(rollout, actor, critic, AGENT)  # asks for more steps; the answer is not back
    link.pull(actor, critic)  # not ready: the next rollout starts on the weights it has
    assert [link.reserve(), link.reserve()] == [2, 3]
    assert link.reserve() == 4  # out of steps: waits for the answer, which has new weights
    assert first_weight() == pytest.approx(0.01)  # ... held, not loaded mid-rollout
    link.push(rollout, actor, critic, AGENT)
    link.pull(actor, critic)
    assert first_weight() == pytest.approx(0.02)  # the next rollout starts on them
