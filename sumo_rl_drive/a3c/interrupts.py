"""Ctrl-C (and a `kill` that stops a run) held back over a few statements that must
happen together."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Run the block with SIGINT held back, and SIGTERM where a Python handler takes it
    (``sumo-rl-drive train``'s, which raises :class:`KeyboardInterrupt` as Ctrl-C does):
    one that arrives meanwhile is handed to its handler as the block ends. SIGTERM's
    default (the process ends) is left as it is. Off the main thread (where Python
    delivers no signal) the block just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        caught.append(signum)

    held = {signal.SIGINT: signal.signal(signal.SIGINT, hold)}
    if callable(signal.getsignal(signal.SIGTERM)):
        held[signal.SIGTERM] = signal.signal(signal.SIGTERM, hold)
    try:
        yield
    finally:
        for sig, previous in held.items():
            signal.signal(sig, previous)
        for signum in dict.fromkeys(caught):  # each once, in the order they came
            previous = held[signal.Signals(signum)]
            if callable(previous):  # Python's own SIGINT handler raises KeyboardInterrupt
                previous(signum, None)
