"""``train --backend ray``: A3C workers as Ray actors, the shared state in a parameter server.

Each worker is an actor asking Ray for one CPU, with its own env (its own libsumo, one
per process) and the same rollout loop as the multiprocess backend
(:class:`~sumo_rl_drive.a3c.worker.RolloutLoop`); it reaches the learner through
:class:`RayLink`: step numbers in blocks of ``t_max``, one update per rollout that sends
the clipped gradients and the rollout's observations to the :class:`ParameterServer`
actor (no CPU of its own) and gets the fresh weights and the next block back, without
holding up the next rollout (it starts on them if they are back): a Ray call through the
object store, or, on the server's node, shared memory and a FIFO. The trainer drives
each worker in chunks of about a second (``run``), collects the episodes and rollouts
each chunk reports, and writes every file itself, as with the multiprocess backend. A worker whose
process dies is replaced with a fresh seed; the chunk it was running is lost (its
episodes are never written, so none is written twice).

Ray is an optional dependency (``pip install -e '.[ray]'``); this module imports it only
when a backend is built.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import sys
import threading
import time
from typing import Any

from sumo_rl_drive.a3c.checkpoint import load_models_state, models_state
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EnvContractError
from sumo_rl_drive.a3c.messages import (
    Message,
    WorkerEnded,
    WorkerExit,
    WorkerFailed,
    WorkerStarted,
)
from sumo_rl_drive.a3c.networks import Actor, Critic
from sumo_rl_drive.a3c.node_exchange import (
    ExchangeBuffers,
    ExchangeSizes,
    create_exchange,
    remove_exchange,
)
from sumo_rl_drive.a3c.node_signal import WorkerSignal
from sumo_rl_drive.a3c.parameter_server import (
    FlatWeights,
    ParameterServer,
    flatten_grads,
    load_flat,
)
from sumo_rl_drive.a3c.pool import count_restart
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.update import UpdateStats, rollout_gradients, set_learner_numerics
from sumo_rl_drive.a3c.worker import (
    Rollout,
    RolloutLoop,
    SourceChangedError,
    WorkerSpec,
    next_launch,
    peak_rss_kb,
)
from sumo_rl_drive.errors import ConfigError, TrainingError

CHUNK_S = 1.0  # a worker's ``run`` call lasts about this long [s]
# run calls queued on each worker: the next chunk starts the moment one returns, not when
# the trainer's next poll (up to 50 ms later) has taken its result
CHUNKS_QUEUED = 2
# a worker keeps up to this many blocks of t_max step numbers in hand, so a rollout's
# steps are there when it starts and it never waits on the server's answer for them (with
# one block, a rollout that used all its steps waited a round trip before the next)
STEPS_AHEAD = 2
_BY_SIGNAL = "exchange"  # RayLink.pending of an update sent through the node exchange


def import_ray() -> Any:
    """The ``ray`` module, or a one-line :class:`ConfigError` naming the extra."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--backend ray: Ray is not installed; install the extra: pip install -e '.[ray]'"
        ) from None
    return ray


_connected_here = False  # this process started (or joined) the Ray it is connected to


def connect(address: str | None, workers: int) -> bool:
    """Connect this process to Ray once: join ``address``, or start a local Ray with one
    CPU per worker. Returns whether this call connected (so its caller shuts it down).

    Raises:
        ConfigError: Ray is not installed, or the cluster cannot be reached (one line).
    """
    global _connected_here
    ray = import_ray()
    if ray.is_initialized():
        return False
    if address:
        _check_reachable(address)
    options: dict[str, Any] = {"log_to_driver": False, "logging_level": "ERROR"}
    # ray.init replaces SIGTERM's handler (with sys.exit, and its core worker's with an
    # abort): the trainer's own (`kill PID` stops a run and saves it) is put back
    on_term = signal.getsignal(signal.SIGTERM)
    try:
        if address:
            ray.init(address=address, **options)
        else:  # a local Ray's workers inherit this environment: let them import what
            # this process imports (an env factory's module, say)
            os.environ["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
            # Ray nices its workers to 15; the mp backend's run at the trainer's priority
            # address "local": a new Ray of our own, never one a previous run left behind
            ray.init(address="local", num_cpus=workers, include_dashboard=False,
                     _system_config={"worker_niceness": 0}, **options)  # fmt: skip
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        where = f"--address {address}" if address else "--backend ray"
        raise ConfigError(f"{where}: cannot start or join Ray ({first})") from None
    finally:
        if on_term is not None and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, on_term)
    _connected_here = True
    return True


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A one-line :class:`ConfigError` unless ``HOST:PORT`` accepts a TCP connection (Ray
    itself would retry for minutes); ``auto`` and other forms are left to Ray."""
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(
            f"--address {address}: cannot reach the Ray cluster ({reason}); start it with "
            "`ray start --head` and give the address it prints"
        ) from None


def disconnect() -> None:
    """Shut down the Ray connection :func:`connect` made (if any)."""
    global _connected_here
    if _connected_here:
        import_ray().shutdown()
        _connected_here = False


class RayLink:
    """:class:`~sumo_rl_drive.a3c.worker.LearnerLink` to a parameter-server actor: one
    update per rollout (its gradients and observations in, the new weights and the next
    block of global steps out), a Ray call with flat arrays on the wire; on the server's
    node shared memory and a FIFO instead, no Ray call (:meth:`_open_exchange`).

    The update does not block the worker: the next rollout starts on the new weights if
    they are back when it starts, else on the weights it has (at most one update old, as
    a Hogwild worker's can be); a worker waits only for its last update before it sends
    the next (step numbers it reserves ahead, :data:`STEPS_AHEAD`). Weights that arrive
    during a rollout are held until the next :meth:`pull`: a rollout acts on, and its
    gradients are computed on, the one set of weights it started with, as in A3C.
    """

    def __init__(self, server: Any, block: int, worker: int = 0) -> None:
        self.server, self.block, self.worker = server, block, worker
        self.steps: list[int] = []  # reserved, not yet used global steps
        self.pending: Any = None  # the last push call, until its result is taken
        self.asked = False  # whether that call reserves steps
        self.outbox: list[Message] = []
        self.budget_left = True
        self.held: FlatWeights | None = None  # weights that came back during a rollout
        self.exchange: ExchangeBuffers | None = None  # on the server's node: shared memory
        self.signal: WorkerSignal | None = None  # ... and the FIFOs that signal its calls
        self.pushes = 0  # calls sent through the exchange
        self._first = True

    def pull(self, actor: Actor, critic: Critic) -> None:
        ray = import_ray()
        if self._first:  # the first rollout
            self._first = False
            self._open_exchange(actor, critic)
            self.held = ray.get(self.server.flat_weights.remote())
        elif self.pending is not None and self._answered():
            self._collect()
        if self.held is not None:
            load_flat(actor, critic, self.held)
            self.held = None

    def _answered(self) -> bool:
        """Whether the pending call is back (non-blocking); through an exchange, its done
        count says so for the price of reading it (``ray.wait`` costs a millisecond on
        two busy cores)."""
        if self.exchange is not None:
            return int(self.exchange.done[0]) >= self.pushes
        ready, _ = import_ray().wait([self.pending], timeout=0)
        return bool(ready)

    def _open_exchange(self, actor: Actor, critic: Critic) -> None:
        """On the parameter server's node, hand gradients and weights over through shared
        memory (:mod:`~sumo_rl_drive.a3c.node_exchange`), each update signalled through a
        FIFO (:mod:`~sumo_rl_drive.a3c.node_signal`) instead of a Ray call; elsewhere, or
        where no such file can be made, through the object store."""
        ray = import_ray()
        here = ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
        if not here or ray.get(self.server.node_id.remote()) != here:
            return
        made = create_exchange(ExchangeSizes.of(actor, critic, self.block))
        if made is None:
            return
        path, buffers = made
        try:
            signal = WorkerSignal(path)  # its ends first: the server's open never waits
        except OSError:  # (no descriptor left, say): the object store
            remove_exchange(path)
            return
        try:
            ray.get(self.server.attach.remote(self.worker, path))
        except ray.exceptions.RayTaskError:  # the server could not take it: the object store
            signal.close()
            return
        except BaseException:
            signal.close()
            raise
        finally:
            remove_exchange(path)  # both have it open: no file is left behind
        signal.connected()
        self.exchange, self.signal = buffers, signal

    def _collect(self) -> None:
        """Take the pending call's result: hold its weights for the next pull, keep its
        steps."""
        if self.exchange is not None and self.signal is not None:
            self.pending = None
            self.signal.wait()
            turn, first, count = (int(v) for v in self.exchange.reply)
            self.held = self.exchange.params[turn], self.exchange.buffers[turn]
        else:
            result = import_ray().get(self.pending)
            self.pending = None
            self.held, first, count = result
        if self.asked:
            self.steps = list(range(first + count - 1, first - 1, -1)) + self.steps
            self.budget_left = count > 0

    def reserve(self) -> int | None:
        if not self.steps and self.pending is not None and self.asked:
            self._collect()  # its block of steps is what this rollout needs
        if not self.steps and self.budget_left:
            ask = STEPS_AHEAD * self.block
            first, count = import_ray().get(self.server.reserve.remote(ask))
            self.steps = list(range(first + count - 1, first - 1, -1))  # popped in order
            self.budget_left = count > 0
        return self.steps.pop() if self.steps else None

    def push(self, rollout: Rollout, actor: Actor, critic: Critic, agent: AgentConfig) -> Any:
        stats: UpdateStats = rollout_gradients(*rollout, actor, critic, agent)
        if self.pending is not None:
            self._collect()  # one update in flight per worker (and its buffers read)
        self.asked = self.budget_left and len(self.steps) < STEPS_AHEAD * self.block
        ask = self.block if self.asked else 0
        finite = not math.isnan(stats.policy_loss)
        obs = rollout.obs.numpy()
        if self.exchange is not None and self.signal is not None:
            if finite:
                flatten_grads(actor, critic, self.exchange.grads)
            self.exchange.obs[: obs.size] = obs.reshape(-1)
            self.exchange.request[:] = (finite, len(obs), ask)
            self.signal.ring()
            self.pending = _BY_SIGNAL
            self.pushes += 1
        else:
            grads = flatten_grads(actor, critic) if finite else None
            self.pending = self.server.push_flat.remote(grads, obs, ask)
        return stats

    def flush(self) -> None:
        """Wait for the last update (before the worker stops)."""
        if self.pending is not None:
            self._collect()

    def send(self, message: Any) -> None:
        self.outbox.append(message)


class WorkerActor:
    """A Ray actor around one :class:`RolloutLoop` (wrapped by ``ray.remote`` at run time)."""

    def __init__(self, spec: WorkerSpec, server: Any) -> None:
        set_learner_numerics()
        self.spec = spec
        self.link = RayLink(server, spec.agent.t_max, spec.slot)
        self.loop = RolloutLoop(spec, self.link)
        self.finished = False  # the loop ended (budget spent, or failed): closed

    def where(self) -> tuple[str, int]:
        """(node, pid): the Ray node id (the host name outside a cluster) and the process."""
        ray = import_ray()
        node = ray.get_runtime_context().get_node_id() if ray.is_initialized() else ""
        return node or socket.gethostname(), os.getpid()

    def run(self, seconds: float) -> tuple[list[Message], bool, tuple[str, int]]:
        """Rollouts for about ``seconds``; the messages since the last call, whether
        the budget has steps left (if not, the loop is closed and a :class:`WorkerExit`
        is the last message), and :meth:`where` it runs."""
        if self.finished:  # a chunk queued behind the one that ended the loop
            return [], False, self.where()
        deadline = time.monotonic() + seconds
        try:
            going = True
            while going and time.monotonic() < deadline:
                going = self.loop.rollout()
        except Exception as exc:
            error = f"{type(exc).__name__}: {exc}".splitlines()[0]
            fatal = isinstance(exc, SourceChangedError | EnvContractError)
            self.link.outbox.append(WorkerFailed(self.spec.slot, error, fatal))
            self.finished = True
            self.loop.env.close()
            out, self.link.outbox = self.link.outbox, []
            return out, False, self.where()
        if not going:
            self.finished = True
            self.link.flush()
            self.loop.env.close()
            self.link.outbox.append(WorkerExit(self.spec.slot, peak_rss_kb()))
        out, self.link.outbox = self.link.outbox, []
        return out, going, self.where()


class RayBackend:
    """The trainer's handle on a Ray run: the parameter server and the worker actors.

    The same interface as :class:`~sumo_rl_drive.a3c.backend.MpBackend`: the trainer
    polls it for messages, reads the global step, and takes the models for checkpoints.
    """

    def __init__(
        self,
        spec: WorkerSpec,
        run_seed: int,
        shared: SharedModels,
        global_step: int,
        launches: list[int],
        max_restarts: int,
        workers: int,
        address: str | None,
    ) -> None:
        ray = import_ray()
        self.ray = ray
        connect(address, workers)
        self._spec, self._run_seed, self._shared = spec, run_seed, shared
        self.launches, self.restarts, self._max_restarts = launches, 0, max_restarts
        # no task events (the dashboard's and state API's record of every call): they
        # cost each of the ~170 calls a second a share of its CPU on both sides
        server_cls = ray.remote(num_cpus=0, enable_task_events=False)(ParameterServer)
        self.server = server_cls.remote(
            spec.agent, spec.obs_size, spec.action_size, models_state(shared), global_step,
            spec.step_budget,
        )  # fmt: skip
        self._actor_cls = ray.remote(num_cpus=1, max_restarts=0, enable_task_events=False)(
            WorkerActor
        )
        self._actors: dict[int, Any] = {}
        self._calls: dict[Any, int] = {}  # pending run() call -> slot
        self._where: dict[int, tuple[str, int]] = {}
        self._stopping = False
        self._launch_of: dict[int, int] = {}  # slot -> launch number of its live actor
        self._events: list[Message] = []  # WorkerStarted / WorkerEnded not yet polled
        # the parameter server's last state, read just before shutdown ends it: a stop's
        # checkpoint (Ctrl-C, `kill PID`) is saved after the shutdown
        self._final: tuple[int, bool, Any] | None = None

    # -------------------------------------------------------------- workers
    def start(self, slot: int) -> None:
        spec, launch = next_launch(self._spec, self._run_seed, self.launches, slot)
        actor = self._actor_cls.remote(spec, self.server)
        self._actors[slot] = actor
        self._where[slot] = ("", 0)
        self._launch_of[slot] = launch
        for _ in range(CHUNKS_QUEUED):  # the first says where it runs when it returns
            self._calls[actor.run.remote(CHUNK_S)] = slot

    def start_all(self, workers: int) -> None:
        for slot in range(workers):
            self.start(slot)

    def pids(self) -> dict[int, int]:
        return {slot: self._where[slot][1] for slot in self._actors if self._where[slot][1]}

    def all_done(self) -> bool:
        return not self._calls

    def poll(self) -> list[Message]:
        ray = self.ray
        out, self._events = self._events, []
        if not self._calls:
            return out
        ready, _ = ray.wait(list(self._calls), num_returns=len(self._calls), timeout=0)
        order = {ref: i for i, ref in enumerate(self._calls)}  # a slot's chunks in turn
        for ref in sorted(ready, key=order.__getitem__):
            if ref not in self._calls:  # its actor was dropped since
                continue
            slot = self._calls.pop(ref)
            try:
                messages, going, where = ray.get(ref)
            except ray.exceptions.RayError as exc:  # the actor died, or never started
                self._replace(slot, _first_line(exc))
                continue
            if self._where[slot][1] == 0:  # its first chunk: now we know where it runs
                out.append(WorkerStarted(slot, self._launch_of[slot], *where))
            self._where[slot] = where
            out += messages
            failed = next((m for m in messages if isinstance(m, WorkerFailed)), None)
            if failed is not None:
                self._drop(slot, failed.error)
                if failed.fatal:
                    raise TrainingError(f"worker {slot}: {failed.error}")
                self._replace(slot, failed.error, already_dropped=True)
            elif going and not self._stopping:
                self._calls[self._actors[slot].run.remote(CHUNK_S)] = slot
            elif going and slot in self._calls.values():
                pass  # stopping: the chunk queued behind this one still reports
            else:
                self._drop(slot, "stopped" if going else "ok")
        return out

    def _drop(self, slot: int, exit_: str) -> None:
        for ref in [r for r, s in self._calls.items() if s == slot]:  # its queued chunk
            del self._calls[ref]
        actor = self._actors.pop(slot, None)
        if actor is not None:
            self.ray.kill(actor)
            if self._where[slot][1]:  # it had started: its workers.csv row
                self._events.append(WorkerEnded(slot, self._launch_of[slot], exit_))

    def _replace(self, slot: int, why: str, already_dropped: bool = False) -> None:
        pid = self._where.get(slot, ("", 0))[1]
        _log(f"worker {slot} ({f'pid {pid}' if pid else 'not started'}) died: {why}")
        if not already_dropped:
            self._drop(slot, why)
        if self._stopping or self.global_step() >= self._spec.step_budget:
            return
        self.restarts = count_restart(self.restarts, self._max_restarts, slot, why)
        self.start(slot)
        _log(f"worker {slot} replaced")

    def enforce_join_timeout(self, now: float) -> None:
        """Nothing to enforce: a chunk ends within about a second."""

    def request_stop(self) -> None:
        self._stopping = True

    def shutdown(self, timeout_s: float) -> None:
        self._stopping = True
        deadline = time.monotonic() + timeout_s
        while self._calls and time.monotonic() < deadline:
            self.poll()
            time.sleep(0.02)
        for slot in list(self._actors):
            self._drop(slot, "stopped")
        self._calls.clear()
        if self._final is None and self.ray.is_initialized():
            try:
                server = self.server
                self._final = self.ray.get(
                    [server.global_step.remote(), server.finite.remote(), server.state.remote()]
                )
            except Exception:  # a dead parameter server: nothing to keep, the calls say so
                pass
        disconnect()

    # -------------------------------------------------------------- learner state
    def global_step(self) -> int:
        if self._final is not None:
            return int(self._final[0])
        return int(self.ray.get(self.server.global_step.remote()))

    def finite(self) -> bool:
        if self._final is not None:
            return bool(self._final[1])
        return bool(self.ray.get(self.server.finite.remote()))

    def models(self) -> SharedModels:
        """The trainer's copy of the models, refreshed from the parameter server (after
        :meth:`shutdown`, its last state)."""
        state = self._final[2] if self._final is not None else None
        load_models_state(self._shared, state or self.ray.get(self.server.state.remote()))
        return self._shared


def _first_line(exc: BaseException) -> str:
    """The exception's type and the last line of its message (Ray's are tracebacks)."""
    lines = [ln for ln in str(exc).strip().splitlines() if ln.strip()]
    return f"{type(exc).__name__}: {lines[-1].strip()}" if lines else type(exc).__name__


def _log(message: str) -> None:
    print(f"a3c: {message}", file=sys.stderr, flush=True)
