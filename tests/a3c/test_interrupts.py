"""Ctrl-C held back over statements that must happen together (the run's episode rows)."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import pytest

from sumo_rl_drive.a3c.interrupts import interrupts_deferred


@pytest.fixture
def python_handler() -> Iterator[None]:
    """SIGINT as in an interactive run (a background job may start with it ignored)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_ctrl_c_inside_the_block_is_raised_after_it(python_handler: None) -> None:
    done = []
    with pytest.raises(KeyboardInterrupt), interrupts_deferred():
        os.kill(os.getpid(), signal.SIGINT)
        done.append("both statements ran")
    assert done == ["both statements ran"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_a_ctrl_c_the_block_just_runs(python_handler: None) -> None:
    with interrupts_deferred():
        value = 1
    assert value == 1 and signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_ctrl_c_stays_ignored() -> None:
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


def test_a_kill_with_a_python_handler_inside_the_block_is_raised_after_it(
    python_handler: None,
) -> None:
    def stop(signum: int, frame: object) -> None:  # as `sumo-rl-drive train` sets it
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, stop)
    try:
        done = []
        with pytest.raises(KeyboardInterrupt), interrupts_deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            done.append("both statements ran")
        assert done == ["both statements ran"]
        assert signal.getsignal(signal.SIGTERM) is stop
    finally:
        signal.signal(signal.SIGTERM, before)


def test_sigterm_without_a_python_handler_is_not_held(python_handler: None) -> None:
    before = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with interrupts_deferred():
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, before)
