"""Where the workers run and how gradients and weights travel: the trainer's backend seam.

The trainer (:mod:`sumo_rl_drive.a3c.trainer`) supervises a :class:`Backend`: it starts
the workers, collects their messages, reads the global step and takes the models for
checkpoints and evaluations. The worker loop itself is shared
(:class:`~sumo_rl_drive.a3c.worker.RolloutLoop`); a backend only gives it its
:class:`~sumo_rl_drive.a3c.worker.LearnerLink`.

- ``mp`` (:class:`MpBackend`, the default): one process per worker on this machine, the
  networks and optimizers in shared memory (Hogwild), a locked step counter.
- ``ray`` (:class:`~sumo_rl_drive.a3c.ray_backend.RayBackend`): Ray actors, locally or
  on a cluster, the shared state in a parameter-server actor.
"""

from __future__ import annotations

from typing import Any, Literal, Protocol

from sumo_rl_drive.a3c.checkpoint import all_finite
from sumo_rl_drive.a3c.messages import Message
from sumo_rl_drive.a3c.pool import WorkerPool
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.worker import WorkerSpec

BackendName = Literal["mp", "ray"]
BACKENDS: tuple[BackendName, ...] = ("mp", "ray")


class Backend(Protocol):
    """What the trainer needs of the workers and the shared learner state."""

    @property
    def launches(self) -> list[int]:
        """Per slot, the workers launched so far (their seeds derive from it)."""
        ...

    @property
    def restarts(self) -> int:
        """Workers replaced this session."""
        ...

    def start_all(self, workers: int) -> None: ...

    def poll(self) -> list[Message]:
        """Messages since the last poll; dead workers are replaced here."""
        ...

    def pids(self) -> dict[int, int]: ...

    def all_done(self) -> bool: ...

    def enforce_join_timeout(self, now: float) -> None: ...

    def request_stop(self) -> None: ...

    def shutdown(self, timeout_s: float) -> None: ...

    def global_step(self) -> int: ...

    def finite(self) -> bool:
        """Whether the shared weights are all finite."""
        ...

    def models(self) -> SharedModels:
        """The shared networks and optimizers as they are now (in this process)."""
        ...


class MpBackend:
    """Worker processes of this machine around shared-memory models."""

    def __init__(
        self,
        ctx: Any,
        spec: WorkerSpec,
        run_seed: int,
        shared: SharedModels,
        global_step: int,
        launches: list[int],
        max_restarts: int,
        join_timeout_s: float,
    ) -> None:
        self.shared = shared
        self.counter = ctx.Value("q", global_step, lock=ctx.Lock())
        self.stop = ctx.RawValue("b", 0)
        self.pool = WorkerPool(
            ctx, spec, run_seed, shared, self.counter, self.stop, launches, max_restarts,
            join_timeout_s,
        )  # fmt: skip

    @property
    def launches(self) -> list[int]:
        return self.pool.launches

    @property
    def restarts(self) -> int:
        return self.pool.restarts

    def start_all(self, workers: int) -> None:
        self.pool.start_all(workers)

    def poll(self) -> list[Message]:
        return self.pool.poll()

    def pids(self) -> dict[int, int]:
        return self.pool.pids()

    def all_done(self) -> bool:
        return self.pool.all_done()

    def enforce_join_timeout(self, now: float) -> None:
        self.pool.enforce_join_timeout(now)

    def request_stop(self) -> None:
        self.stop.value = 1

    def shutdown(self, timeout_s: float) -> None:
        self.pool.shutdown(timeout_s)

    def global_step(self) -> int:
        return int(self.counter.get_obj().value)  # lock-free read

    def finite(self) -> bool:
        return all_finite(self.shared.actor) and all_finite(self.shared.critic)

    def models(self) -> SharedModels:
        return self.shared
