"""A training run's settings (:class:`TrainConfig`) and its outcome (:class:`TrainSummary`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from sumo_rl_drive.a3c.backend import BACKENDS, BackendName
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.periodic_eval import PeriodicEvaluation
from sumo_rl_drive.a3c.tensorboard import require_tensorboard
from sumo_rl_drive.a3c.worker import EnvFactory
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.seeds import check_seed

WORKER_MEMORY_BYTES = 400 * 1024**2
"""What one worker process may need [bytes]: its peak RSS is ~350 MB with the paper's
networks (README, Benchmarks), 400 MB its target."""


def max_workers() -> tuple[int, str]:
    """How many worker processes this machine can hold, and why: at most 4 per CPU and
    one per :data:`WORKER_MEMORY_BYTES` of total RAM (never fewer than 1)."""
    cpus = os.cpu_count() or 1
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not known on this platform
        ram = 0
    if ram <= 0:
        return 4 * cpus, f"4 × {cpus} CPUs"
    by_ram = max(1, ram // WORKER_MEMORY_BYTES)
    why = f"min(4 × {cpus} CPUs, {ram / 1024**3:.1f} GiB RAM / 400 MB per worker = {by_ram})"
    return min(4 * cpus, by_ram), why


def check_workers(workers: int, what: str) -> int:
    """``workers`` if this machine can hold that many worker processes (see
    :func:`max_workers`), else a :class:`ConfigError` naming ``what``, the limit and why."""
    limit, why = max_workers()
    if workers > limit:
        raise ConfigError(
            f"{what}: {workers} workers is more than this machine can hold: at most {limit} = {why}"
        )
    return workers


@dataclass(frozen=True)
class TrainerStatus:
    """What the ``monitor`` hook receives on every supervision tick (trainer process)."""

    global_step: int
    steps: int  # the budget
    worker_pids: Mapping[int, int]  # worker slot -> pid of its live process
    worker_restarts: int


@dataclass(frozen=True)
class TrainConfig:
    """One training run. ``env_factory(seed)`` must be picklable (module-level or partial)."""

    env_factory: EnvFactory
    agent: AgentConfig
    out_dir: Path
    steps: int  # global step budget, in total (a resumed run stops at the same budget)
    workers: int = 2
    seed: int = 0
    resume: bool = False
    init_from: Path | None = None  # a fresh run starts from this checkpoint's weights
    resolved_config: Mapping[str, Any] = field(default_factory=dict)  # into config.yaml
    progress: bool = False  # tqdm bar on stderr and a final summary line on stdout
    start_method: Literal["spawn", "forkserver"] = "spawn"
    backend: BackendName = "mp"  # where the workers run (sumo_rl_drive.a3c.backend)
    ray_address: str | None = None  # backend "ray": join this cluster (None: a local Ray)
    join_timeout_s: float = 30.0  # after the budget, wait this long, then terminate [s]
    max_worker_restarts: int = 10  # replacements allowed per session before giving up
    monitor: Callable[[TrainerStatus], None] | None = None  # called every tick (~50 ms)
    evaluation: PeriodicEvaluation | None = None  # evaluations.csv and best.pt if set
    tensorboard: bool = False  # also write the scalars as TensorBoard events (RUN/tensorboard)

    def __post_init__(self) -> None:
        if self.tensorboard:
            require_tensorboard()
        checks = [
            (self.steps >= 1, "steps", "an integer >= 1"),
            (self.workers >= 1, "workers", "an integer >= 1"),
            (
                self.start_method in ("spawn", "forkserver"),
                "start_method",
                "'spawn' or 'forkserver'",
            ),
            (self.join_timeout_s > 0, "join_timeout_s", "> 0"),
            (self.max_worker_restarts >= 0, "max_worker_restarts", ">= 0"),
            (self.backend in BACKENDS, "backend", " or ".join(repr(b) for b in BACKENDS)),
            (
                not (self.resume and self.init_from is not None),
                "init_from",
                "unset on resume (the run's own checkpoint is used)",
            ),
        ]
        for ok, name, allowed in checks:
            if not ok:
                raise ConfigError(
                    f"TrainConfig: field '{name}' must be {allowed}, got {getattr(self, name)!r}"
                )
        check_seed(self.seed, "TrainConfig: field 'seed'")
        check_workers(self.workers, "TrainConfig: field 'workers'")
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        if self.init_from is not None:
            object.__setattr__(self, "init_from", Path(self.init_from))


@dataclass(frozen=True)
class TrainSummary:
    """Outcome of :func:`train`. Cumulative figures include the sessions before a resume."""

    out_dir: Path
    checkpoint: Path
    global_step: int
    session_steps: int  # global steps of this session (after the resumed checkpoint's)
    episodes: int
    sim_time_s: float  # cumulative simulated time [s]
    wall_time_s: float  # cumulative wall time [s]
    steps_per_s: float  # this session, from its first to its last env step [steps/s]
    mean_return: float | None  # mean of this session's last (up to) 100 episode returns
    collisions_per_1000s: float | None  # cumulative, per 1000 s simulated
    worker_restarts: int
    worker_peak_rss_mb: tuple[float, ...]  # per worker process that exited normally [MiB]
