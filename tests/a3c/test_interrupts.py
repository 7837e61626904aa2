"""Ctrl-C held back over statements that must happen together (the run's episode rows)."""

from __future__ import annotations

import os
import signal

import pytest

from sumo_rl_drive.a3c.interrupts import interrupts_deferred


def test_a_ctrl_c_inside_the_block_is_raised_after_it() -> None:
    done = []
    with pytest.raises(KeyboardInterrupt), interrupts_deferred():
        os.kill(os.getpid(), signal.SIGINT)
        done.append("both statements ran")
    assert done == ["both statements ran"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_a_ctrl_c_the_block_just_runs() -> None:
    with interrupts_deferred():
        value = 1
    assert value == 1 and signal.getsignal(signal.SIGINT) is signal.default_int_handler
