"""A training run's settings (:class:`TrainConfig`) and its outcome (:class:`TrainSummary`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.worker import EnvFactory
from sumo_rl_drive.errors import ConfigError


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
    join_timeout_s: float = 30.0  # after the budget, wait this long, then terminate [s]
    max_worker_restarts: int = 10  # replacements allowed per session before giving up
    monitor: Callable[[TrainerStatus], None] | None = None  # called every tick (~50 ms)

    def __post_init__(self) -> None:
        checks = [
            (self.steps >= 1, "steps", "an integer >= 1"),
            (self.workers >= 1, "workers", "an integer >= 1"),
            (self.seed >= 0, "seed", "an integer >= 0"),
            (
                self.start_method in ("spawn", "forkserver"),
                "start_method",
                "'spawn' or 'forkserver'",
            ),
            (self.join_timeout_s > 0, "join_timeout_s", "> 0"),
            (self.max_worker_restarts >= 0, "max_worker_restarts", ">= 0"),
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
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        if self.init_from is not None:
            object.__setattr__(self, "init_from", Path(self.init_from))


@dataclass(frozen=True)
class TrainSummary:
    """Outcome of :func:`train`. Cumulative figures include the sessions before a resume."""

    out_dir: Path
    checkpoint: Path
    global_step: int
    episodes: int
    sim_time_s: float  # cumulative simulated time [s]
    wall_time_s: float  # cumulative wall time [s]
    steps_per_s: float  # this session, from its first to its last env step [steps/s]
    mean_return: float | None  # mean of this session's last (up to) 100 episode returns
    collisions_per_1000s: float | None  # cumulative, per 1000 s simulated
    worker_restarts: int
    worker_peak_rss_mb: tuple[float, ...]  # per worker process that exited normally [MiB]
