"""A finished training episode: the record that defines ``episodes.csv``, and its tracker.

A worker accumulates the running episode in an :class:`EpisodeTracker` from the env's
``info`` dicts and sends the :class:`EpisodeRecord` when it ends; the trainer numbers it
and writes it as one row. The record's fields are the CSV's columns, in order, so a new
per-episode metric is one field here and one line in the tracker.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from sumo_rl_drive.errors import TrainingError

REQUIRED_INFO_KEYS = ("speed_kmh", "collision", "offroad", "sim_time_s")


class EnvContractError(TrainingError):
    """The env breaks the learner's contract (spaces, info keys): restarting cannot help."""


@dataclass(frozen=True)
class EpisodeRecord:
    """One row of ``episodes.csv`` (times in s, speed in km/h)."""

    worker: int  # the worker slot that drove it
    episode: int  # numbered by the trainer in arrival order, from 1 (0 until then)
    global_step: int  # the global step of its last env step
    steps: int
    sim_time_s: float
    ret: float = field(metadata={"column": "return"})
    end: str  # "collision", "offroad", "time_limit" or "terminated"
    collisions: int
    mean_speed_kmh: float
    wall_time_s: float  # the run's cumulative wall time when the trainer wrote it

    def numbered(self, episode: int, wall_time_s: float) -> EpisodeRecord:
        """The record as written: its number and wall time set, times rounded."""
        return dataclasses.replace(
            self,
            episode=episode,
            sim_time_s=round(self.sim_time_s, 6),
            wall_time_s=round(wall_time_s, 3),
        )

    def row(self) -> dict[str, object]:
        """The CSV row: ``{column: value}``."""
        return {c: getattr(self, f.name) for c, f in zip(EPISODE_COLUMNS, _FIELDS, strict=True)}


_FIELDS = dataclasses.fields(EpisodeRecord)
EPISODE_COLUMNS: tuple[str, ...] = tuple(f.metadata.get("column", f.name) for f in _FIELDS)
"""``episodes.csv``'s columns: :class:`EpisodeRecord`'s fields."""


@dataclass
class EpisodeTracker:
    """Running statistics of the current episode."""

    steps: int = 0
    ret: float = 0.0
    speed_sum_kmh: float = 0.0
    collisions: int = 0
    sim_time_s: float = 0.0
    _colliding: bool = field(default=False, repr=False)

    def add(self, reward: float, info: dict[str, Any]) -> float:
        """Record one step; returns the simulated time it covered [s]."""
        missing = [k for k in REQUIRED_INFO_KEYS if k not in info]
        if missing:
            raise EnvContractError(f"env info lacks {missing} (needs {list(REQUIRED_INFO_KEYS)})")
        self.steps += 1
        self.ret += reward
        self.speed_sum_kmh += float(info["speed_kmh"])
        colliding = bool(info["collision"])
        self.collisions += int(colliding and not self._colliding)
        self._colliding = colliding
        sim_time = float(info["sim_time_s"])
        dt, self.sim_time_s = sim_time - self.sim_time_s, sim_time
        return dt

    def finish(
        self, worker: int, global_step: int, info: dict[str, Any], truncated: bool
    ) -> EpisodeRecord:
        """The record of the episode that ended with ``info`` (not yet numbered)."""
        if info["collision"]:
            end = "collision"
        elif info["offroad"]:
            end = "offroad"
        else:
            end = "time_limit" if truncated else "terminated"
        return EpisodeRecord(
            worker=worker,
            episode=0,
            global_step=global_step,
            steps=self.steps,
            sim_time_s=self.sim_time_s,
            ret=self.ret,
            end=end,
            collisions=self.collisions,
            mean_speed_kmh=self.speed_sum_kmh / max(self.steps, 1),
            wall_time_s=0.0,
        )
