"""The trainer's handle on the worker processes: start, collect, reap, replace, stop."""

from __future__ import annotations

import socket
import sys
import time
from queue import Empty
from typing import Any

from sumo_rl_drive.a3c.messages import Message, WorkerEnded, WorkerFailed, WorkerStarted
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.worker import Counter, Flag, WorkerSpec, next_launch, worker_main
from sumo_rl_drive.errors import TrainingError

_HOST = socket.gethostname()


class WorkerPool:
    """Trainer-side handle on the worker processes: start, collect, reap, replace, stop.

    Each process gets its own queue, so a worker killed while writing cannot jam the
    others' queues. A worker that dies (non-zero exit, killed) before the step budget is
    logged on stderr and replaced by a process with a fresh seed (its slot's launch count
    goes up), at most ``max_restarts`` times per session.
    """

    def __init__(
        self,
        ctx: Any,
        spec: WorkerSpec,
        run_seed: int,
        shared: SharedModels,
        counter: Counter,
        stop: Flag,
        launches: list[int],
        max_restarts: int,
        join_timeout_s: float,
    ) -> None:
        self._ctx = ctx
        self._spec = spec  # template; slot and seed are set per launch
        self._run_seed = run_seed
        self._shared = shared
        self._counter = counter
        self._stop = stop
        self.launches = launches
        self.restarts = 0
        self._max_restarts = max_restarts
        self._join_timeout_s = join_timeout_s
        self._procs: dict[int, Any] = {}
        self._queues: dict[int, Any] = {}
        self._errors: dict[int, WorkerFailed] = {}
        self._budget_reached_at: float | None = None
        self._terminated: set[int] = set()  # pids sent SIGTERM after the join timeout
        self._launch_of: dict[int, int] = {}  # slot -> launch number of its live process
        self._events: list[Message] = []  # WorkerStarted / WorkerEnded not yet polled

    def start(self, slot: int) -> None:
        """Launch a process for ``slot`` (seed from run seed, slot and launch count)."""
        spec, launch = next_launch(self._spec, self._run_seed, self.launches, slot)
        queue = self._ctx.Queue()
        proc = self._ctx.Process(
            target=worker_main,
            name=f"a3c-worker-{slot}",
            daemon=True,
            args=(spec, self._shared, self._counter, self._stop, queue),
        )
        proc.start()
        self._procs[slot], self._queues[slot] = proc, queue
        self._launch_of[slot] = launch
        self._events.append(WorkerStarted(slot, launch, _HOST, proc.pid))

    def start_all(self, workers: int) -> None:
        for slot in range(workers):
            self.start(slot)

    def pids(self) -> dict[int, int]:
        """``slot -> pid`` of the live worker processes."""
        return {s: p.pid for s, p in self._procs.items() if p.exitcode is None}

    def all_done(self) -> bool:
        return not self._procs

    def poll(self) -> list[Message]:
        """Collect every queued message, then reap (and replace) dead workers."""
        messages, self._events = self._events, []
        messages += [m for slot in list(self._queues) for m in self._drain(slot)]
        for slot, proc in list(self._procs.items()):
            if proc.exitcode is not None:
                messages += self._drain(slot, wait_s=0.2)  # its last messages, then close
                self._reap(slot, proc)
        return messages

    def _drain(self, slot: int, wait_s: float = 0.0) -> list[Message]:
        """Queued messages of ``slot``; ``wait_s`` > 0 waits that long for stragglers
        (``get_nowait`` can miss data still in the pipe of a process that just exited)."""
        out: list[Message] = []
        while True:
            try:
                queue = self._queues[slot]
                msg = queue.get(timeout=wait_s) if wait_s > 0 else queue.get_nowait()
            except (Empty, EOFError, OSError):
                return out
            if isinstance(msg, WorkerFailed):
                self._errors[slot] = msg
            out.append(msg)

    def _reap(self, slot: int, proc: Any) -> None:
        code, pid = proc.exitcode, proc.pid
        proc.join()
        proc.close()
        self._queues.pop(slot).close()
        del self._procs[slot]
        err = self._errors.pop(slot, None)
        launch = self._launch_of.pop(slot)
        if code == 0 or pid in self._terminated:  # finished, or terminated after the budget
            self._events.append(WorkerEnded(slot, launch, "ok" if code == 0 else "stopped"))
            return
        why = err.error if err else (f"killed by signal {-code}" if code < 0 else f"exit {code}")
        short = err.error if err else (f"signal {-code}" if code < 0 else f"exit {code}")
        self._events.append(WorkerEnded(slot, launch, short))
        _log(f"worker {slot} (pid {pid}) died: {why}")
        self._unstick_counter()
        if err is not None and err.fatal:
            raise TrainingError(f"worker {slot}: {err.error}")
        if self._stop.value or self._counter_value() >= self._spec.step_budget:
            return
        self.restarts = count_restart(self.restarts, self._max_restarts, slot, why)
        self.start(slot)
        _log(f"worker {slot} replaced (pid {self._procs[slot].pid})")

    def _counter_value(self) -> int:
        return int(self._counter.get_obj().value)  # lock-free read

    def _unstick_counter(self) -> None:
        """Release the step counter's lock if the dead worker died holding it."""
        lock = self._counter.get_lock()
        if lock.acquire(timeout=2.0):
            lock.release()
            return
        _log("the dead worker held the step counter's lock; releasing it")
        lock.release()

    def enforce_join_timeout(self, now: float) -> None:
        """Once the budget is reached, terminate workers still alive after the join timeout."""
        if self._counter_value() < self._spec.step_budget:
            return
        if self._budget_reached_at is None:
            self._budget_reached_at = now
            return
        waited = now - self._budget_reached_at
        for slot, proc in self._procs.items():
            if proc.exitcode is not None or waited <= self._join_timeout_s:
                continue
            if proc.pid not in self._terminated:
                _log(f"worker {slot} (pid {proc.pid}) still running; terminating it")
                proc.terminate()
                self._terminated.add(proc.pid)
            elif waited > 2 * self._join_timeout_s:
                proc.kill()  # it ignored SIGTERM

    def shutdown(self, timeout_s: float) -> None:
        """Stop every worker: set the stop flag, wait ``timeout_s``, terminate, then kill."""
        self._stop.value = 1
        deadline = time.monotonic() + timeout_s
        while any(p.exitcode is None for p in self._procs.values()):
            if time.monotonic() > deadline:
                break
            for slot in list(self._queues):
                self._drain(slot)  # a full pipe would block a worker's exit
            time.sleep(0.02)
        for proc in self._procs.values():
            if proc.exitcode is None:
                proc.terminate()
                proc.join(2.0)
            if proc.exitcode is None:
                proc.kill()
            proc.join()
            proc.close()
        for queue in self._queues.values():
            queue.close()
        self._procs.clear()
        self._queues.clear()


def count_restart(restarts: int, max_restarts: int, slot: int, why: str) -> int:
    """The session's restarts after one more for ``slot`` (died of ``why``); a
    :class:`TrainingError` when that would exceed ``max_restarts``."""
    if restarts >= max_restarts:
        raise TrainingError(
            f"workers died {restarts + 1} times; giving up (last: worker {slot}, {why})"
        )
    return restarts + 1


def _log(message: str) -> None:
    print(f"a3c: {message}", file=sys.stderr, flush=True)
