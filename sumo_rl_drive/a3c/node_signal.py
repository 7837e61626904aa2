"""Wake-ups between a Ray worker and the parameter server on one node, without Ray.

Beside each exchange file (:mod:`~sumo_rl_drive.a3c.node_exchange`) lie two FIFOs:
``call`` (worker to server: a rollout is in the buffers) and ``reply`` (server to worker:
its update is applied, the weights written). Each carries one byte per update. A Ray call
costs about 0.4 ms of CPU on each side; on two cores, with one update per ~20 steps, that
was about a sixth of the machine. A byte through a FIFO costs a few microseconds.

Open order, so no side ever blocks or sees a false end: the worker opens ``call`` for
reading and writing (Linux lets a FIFO be opened so without waiting; the worker never
reads it) and ``reply`` for reading; then the server opens ``call`` for reading and
``reply`` for writing. Either process's death closes its ends: the other reads the end of
the file (the worker's next wait raises :class:`ExchangeClosed`; the server lets the
exchange go). Nothing here imports Ray.
"""

from __future__ import annotations

import os
import select
import threading
from collections.abc import Callable
from pathlib import Path


class ExchangeClosed(RuntimeError):
    """The other side of a node-local exchange is gone (its process ended, or it let the
    exchange go)."""


def fifo_paths(path: str | Path) -> tuple[str, str]:
    """The ``call`` and ``reply`` FIFOs of the exchange file ``path``."""
    return f"{path}.call", f"{path}.reply"


def make_fifos(path: str | Path) -> bool:
    """Make the two FIFOs of exchange ``path``; False (none left) where they cannot be."""
    made: list[str] = []
    try:
        for fifo in fifo_paths(path):
            os.mkfifo(fifo, 0o600)
            made.append(fifo)
    except OSError:
        for fifo in made:
            os.unlink(fifo)
        return False
    return True


def _close(*fds: int) -> None:
    """Close the descriptors (closing one twice is harmless)."""
    for fd in fds:
        try:
            os.close(fd)
        except OSError:
            pass


class WorkerSignal:
    """The worker's ends: :meth:`ring` after writing a rollout, :meth:`wait` for the
    answer (one per ring, in order)."""

    def __init__(self, path: str | Path) -> None:
        call, reply = fifo_paths(path)
        self._call = os.open(call, os.O_RDWR)
        try:
            self._reply = os.open(reply, os.O_RDONLY | os.O_NONBLOCK)
        except OSError:
            os.close(self._call)
            raise

    def connected(self) -> None:
        """The server has its ends open: from now on :meth:`wait` blocks."""
        os.set_blocking(self._reply, True)

    def ring(self) -> None:
        os.write(self._call, b"\1")

    def wait(self) -> None:
        """Block until the server has answered the oldest unanswered ring.

        Raises:
            ExchangeClosed: the server is gone.
        """
        if not os.read(self._reply, 1):
            raise ExchangeClosed(
                "the parameter server closed this worker's exchange (it ended, or failed "
                "on an update: see its log)"
            )

    def close(self) -> None:
        _close(self._call, self._reply)


class ServerSignal:
    """The server's ends of one worker's FIFOs (opened after the worker's)."""

    def __init__(self, path: str | Path) -> None:
        call, reply = fifo_paths(path)
        self.call = os.open(call, os.O_RDONLY | os.O_NONBLOCK)  # polled by the server
        try:
            self._reply = os.open(reply, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:
            os.close(self.call)
            raise

    def rings(self) -> int | None:
        """How many rings are waiting (0: none yet), or None once the worker is gone."""
        try:
            data = os.read(self.call, 64)
        except BlockingIOError:
            return 0
        return len(data) if data else None

    def answer(self) -> None:
        """Tell the worker its oldest ring is answered (a gone worker is found by
        :meth:`rings`, not here)."""
        try:
            os.write(self._reply, b"\1")
        except (BrokenPipeError, BlockingIOError):
            pass

    def close(self) -> None:
        _close(self.call, self._reply)


class SignalHub:
    """The server's side of every worker's FIFOs: one thread, blocked in ``epoll`` on all
    call FIFOs, calls ``answer(key)`` once per ring of exchange ``key`` and ``gone(key)``
    when its worker's end closes, each under ``lock`` (the server's, also held by whoever
    calls :meth:`add` and :meth:`remove`). ``answer`` raising is ``gone`` too, after
    ``failed(key, exc)``; so is an error of the thread's own for every exchange (after
    which it has stopped, and :meth:`add` refuses). ``start`` runs first in the thread
    (per-thread settings, such as the CPU's denormal flushing)."""

    def __init__(
        self,
        lock: threading.RLock,
        answer: Callable[[str], None],
        gone: Callable[[str], None],
        failed: Callable[[str, Exception], None],
        start: Callable[[], None] = lambda: None,
    ) -> None:
        self._lock, self._answer, self._gone, self._failed = lock, answer, gone, failed
        self._start = start
        self._signals: dict[int, tuple[str, ServerSignal]] = {}  # call FIFO fd -> key, ends
        self._poll = select.epoll()
        self._stop_r, self._stop_w = os.pipe()
        self._poll.register(self._stop_r, select.EPOLLIN)
        self._thread = threading.Thread(target=self._serve, name="exchange", daemon=True)
        self._thread.start()

    def add(self, key: str, path: str | Path) -> None:
        """Open exchange ``path``'s FIFOs (the worker's ends are open) and serve them.

        Raises:
            OSError: they cannot be opened or polled (nothing is kept).
            RuntimeError: the thread has stopped (after an error of its own).
        """
        if not self._thread.is_alive():
            raise RuntimeError("the parameter server's exchange thread has stopped")
        signal = ServerSignal(path)
        try:
            self._poll.register(signal.call, select.EPOLLIN)
        except OSError:
            signal.close()
            raise
        self._signals[signal.call] = key, signal

    def remove(self, key: str) -> None:
        """Close exchange ``key``'s FIFOs (its worker's wait then ends with an error)."""
        for fd, (k, signal) in list(self._signals.items()):
            if k == key:
                del self._signals[fd]
                signal.close()  # which also takes it out of the epoll

    def close(self) -> None:
        """Close every FIFO and end the thread."""
        with self._lock:
            for key, _ in list(self._signals.values()):
                self.remove(key)
            os.write(self._stop_w, b"\1")
        self._thread.join()
        for fd in (self._stop_r, self._stop_w):
            os.close(fd)
        self._poll.close()

    def _serve(self) -> None:
        try:
            self._start()
            self._loop()
        except Exception as exc:  # the thread's own failure: no worker is left waiting
            with self._lock:
                for key in {k for k, _ in self._signals.values()}:
                    self._gone(key)
                    self.remove(key)
            try:
                self._failed("the exchange thread", exc)
            except Exception:  # noqa: BLE001 -- nowhere left to tell it; the workers' errors say
                pass

    def _loop(self) -> None:
        while True:
            for fd, _ in self._poll.poll():
                if fd == self._stop_r:
                    return
                with self._lock:
                    key, signal = self._signals.get(fd, ("", None))
                    if signal is None:  # removed since the poll returned
                        continue
                    rings = signal.rings()
                    if rings is None:
                        self._gone(key)
                        self.remove(key)
                        continue
                    try:
                        for _ in range(rings):
                            self._answer(key)
                            signal.answer()
                    except Exception as exc:  # noqa: BLE001 -- told, and the exchange let go
                        self._gone(key)  # forgotten before its FIFOs close and wake the worker
                        self.remove(key)
                        self._failed(key, exc)
