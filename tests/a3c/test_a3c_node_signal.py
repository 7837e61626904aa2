"""The FIFOs that signal node-local updates, without Ray or a parameter server: one answer
per ring, and no worker left waiting when the server's thread fails."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from sumo_rl_drive.a3c.node_exchange import ExchangeSizes, create_exchange, remove_exchange
from sumo_rl_drive.a3c.node_signal import ExchangeClosed, SignalHub, WorkerSignal

SIZES = ExchangeSizes(n_params=4, n_buffers=1, obs_len=2)


def _worker(hub: SignalHub, key: str, directory: Path) -> WorkerSignal:
    made = create_exchange(SIZES, directory=directory)
    assert made is not None
    signal = WorkerSignal(made[0])
    hub.add(key, made[0])
    signal.connected()
    remove_exchange(made[0])
    return signal


def test_each_ring_is_answered_once_in_order(tmp_path: Path) -> None:
    answered: list[str] = []
    hub = SignalHub(threading.RLock(), answered.append, lambda key: None, lambda k, e: None)
    a, b = _worker(hub, "a", tmp_path), _worker(hub, "b", tmp_path)
    for _ in range(3):
        a.ring()
        b.ring()
        a.wait()
        b.wait()
    assert sorted(answered) == ["a"] * 3 + ["b"] * 3
    hub.close()


def test_a_failing_thread_leaves_no_worker_waiting(tmp_path: Path) -> None:
    gone: list[str] = []
    told: list[str] = []

    def answer(key: str) -> None:
        raise RuntimeError("a bug in the update")

    def failed(key: str, exc: Exception) -> None:
        told.append(key)
        raise OSError("stderr is gone")  # the report itself fails: the thread's own error

    hub = SignalHub(threading.RLock(), answer, gone.append, failed)
    a, b = _worker(hub, "a", tmp_path), _worker(hub, "b", tmp_path)
    a.ring()
    with pytest.raises(ExchangeClosed):
        a.wait()
    b.ring()
    with pytest.raises(ExchangeClosed):  # closed too: no wait forever
        b.wait()
    hub._thread.join(timeout=10)  # it told its own error after closing b's FIFOs
    assert sorted(gone) == ["a", "b"] and told == ["a", "the exchange thread"]
    with pytest.raises(RuntimeError, match="exchange thread has stopped"):
        hub.add("c", tmp_path / "no-such-exchange")
