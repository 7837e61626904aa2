"""What a worker process tells the trainer, through its own queue."""

from __future__ import annotations

from typing import NamedTuple

from sumo_rl_drive.a3c.episodes import EpisodeRecord
from sumo_rl_drive.a3c.update import UpdateStats


class RolloutDone(NamedTuple):
    """A worker applied one update: ``steps`` env steps covering ``sim_time_s`` [s], and
    the update's statistics (skipped: non-finite losses)."""

    slot: int
    steps: int
    sim_time_s: float
    update: UpdateStats | None = None


class WorkerExit(NamedTuple):
    """A worker stopped normally; ``peak_rss_kb`` is its own peak RSS [KiB] (-1 unknown)."""

    slot: int
    peak_rss_kb: int


class WorkerFailed(NamedTuple):
    """A worker's env or update raised; ``fatal`` when a replacement would fail the same way."""

    slot: int
    error: str
    fatal: bool


class WorkerStarted(NamedTuple):
    """A backend launched worker ``slot``'s ``launch``-th process (for ``workers.csv``)."""

    slot: int
    launch: int
    node: str  # host name, or Ray node id
    pid: int


class WorkerEnded(NamedTuple):
    """That launch ended: ``ok``, ``signal N``, ``exit N`` or its error."""

    slot: int
    launch: int
    exit: str


Message = RolloutDone | EpisodeRecord | WorkerExit | WorkerFailed | WorkerStarted | WorkerEnded
"""A finished rollout, a finished episode, a normal exit, a failure, or a launch's start
or end (the backend's own record)."""
