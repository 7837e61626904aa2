"""The statistics of a training run, and the CSVs they go to.

:class:`RunStatistics` numbers the workers' finished episodes into ``episodes.csv`` and
writes, per report window, one ``progress.csv`` row (:class:`ProgressRow`: returns,
collisions, speed of the run) and one ``learner.csv`` row (:class:`LearnerRow`: the
updates' losses, entropy, value estimates and gradient norms); it keeps the run's
cumulative counts, the window's figures and the last 100 returns.
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS, EpisodeRecord
from sumo_rl_drive.a3c.interrupts import interrupts_deferred
from sumo_rl_drive.a3c.tensorboard import ScalarStream
from sumo_rl_drive.a3c.update import UpdateStats
from sumo_rl_drive.report.csv_log import CsvLog


@dataclass(frozen=True)
class ProgressRow:
    """One row of ``progress.csv``: cumulative counts and times, the window's rates."""

    global_step: int
    episodes: int  # cumulative
    sim_time_s: float  # cumulative simulated time [s]
    mean_return: float | None  # of the episodes finished in the window (None: none)
    collisions_per_1000s: float | None  # in the window's simulated time (None: none)
    steps_per_s: float | None  # global steps per wall second in the window
    wall_time_s: float  # cumulative [s]

    def row(self) -> dict[str, object]:
        return dataclasses.asdict(self)


PROGRESS_COLUMNS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(ProgressRow))
"""``progress.csv``'s columns: :class:`ProgressRow`'s fields."""


@dataclass(frozen=True)
class LearnerRow:
    """One row of ``learner.csv``: the window's updates, means over those applied."""

    global_step: int
    updates: int  # updates the workers made in the window, skipped ones included
    skipped_fraction: float | None  # share skipped as non-finite (None: no update)
    policy_loss: float | None  # per env step of the rollout
    value_loss: float | None  # per env step of the rollout
    entropy: float | None  # of the policy, per step [nats]
    value_mean: float | None  # the critic's V(s) over the rollouts' states
    actor_grad_norm: float | None  # before clipping
    critic_grad_norm: float | None
    wall_time_s: float

    def row(self) -> dict[str, object]:
        return dataclasses.asdict(self)


LEARNER_COLUMNS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(LearnerRow))
"""``learner.csv``'s columns: :class:`LearnerRow`'s fields."""
_LEARNER_MEANS = LEARNER_COLUMNS[3:-1]


class RunStatistics:
    """Writes ``episodes.csv``, ``progress.csv`` and ``learner.csv`` of a training run from
    worker records (and their rows to the TensorBoard stream, if any).

    Episodes are numbered from ``episodes + 1`` in arrival order. A progress row is written
    when the global step reaches the next multiple of ``report_every`` (one row, at the
    highest multiple reached, if several were passed at once); its ``mean_return`` and
    ``collisions_per_1000s`` cover the episodes finished and the simulated time since the
    previous row (empty when undefined), ``episodes`` and ``sim_time_s`` are cumulative.

    Args:
        wall_clock: cumulative wall time of the run [s], including earlier sessions.
    """

    def __init__(
        self,
        out_dir: str | Path,
        report_every: int,
        *,
        global_step: int = 0,
        episodes: int = 0,
        collisions: int = 0,
        sim_time_s: float = 0.0,
        wall_clock: Callable[[], float],
        stream: ScalarStream | None = None,
    ) -> None:
        out = Path(out_dir)
        self.report_every = report_every
        self.episodes = episodes
        self.collisions = collisions
        self.sim_time_s = sim_time_s
        self._wall_clock = wall_clock
        self.last_row: ProgressRow | None = None
        self._recent: deque[float] = deque(maxlen=100)
        self._last_row_step = global_step
        self._window = _Window(global_step, wall_clock())
        self._episodes_log = CsvLog(out / output_files.EPISODES, EPISODE_COLUMNS)
        self._progress_log = CsvLog(out / output_files.PROGRESS, PROGRESS_COLUMNS)
        self._learner_log = CsvLog(out / output_files.LEARNER, LEARNER_COLUMNS)
        self._stream = stream
        self.last_learner_row: LearnerRow | None = None

    def episode(self, record: EpisodeRecord) -> None:
        """Number a finished episode and write its row: both or neither, also under Ctrl-C
        (a checkpoint saved on the interrupt counted an episode whose row was not written)."""
        row = record.numbered(self.episodes + 1, self._wall_clock()).row()
        with interrupts_deferred():
            self._episodes_log.write(row)
            self.episodes += 1
            self.collisions += record.collisions
            self._recent.append(record.ret)
            self._window.returns.append(record.ret)
            self._window.collisions += record.collisions

    def add_sim_time(self, seconds: float) -> None:
        """Count simulated time covered by the workers' steps [s]."""
        self.sim_time_s += seconds
        self._window.sim_time_s += seconds

    def add_rollout(self, steps: int, sim_time_s: float, update: UpdateStats | None) -> None:
        """Count a worker's rollout of ``steps`` env steps and its update's statistics."""
        self.add_sim_time(sim_time_s)
        if update is None:
            return
        w = self._window
        w.updates += 1
        if not math.isfinite(update.policy_loss):
            w.skipped += 1
            return
        values = (
            update.policy_loss / steps,
            update.value_loss / steps,
            update.entropy,
            update.value_mean,
            update.actor_grad_norm,
            update.critic_grad_norm,
        )
        for name, value in zip(_LEARNER_MEANS, values, strict=True):
            w.sums[name] += value

    def maybe_report(self, global_step: int) -> bool:
        """Write a progress row if ``global_step`` reached the next multiple of report_every."""
        boundary = global_step // self.report_every * self.report_every
        if boundary <= self._last_row_step:
            return False
        self._write_row(boundary, global_step)
        return True

    def final_report(self, global_step: int) -> None:
        """Write the last, possibly partial, window at ``global_step`` (if any steps are left)."""
        if not self.maybe_report(global_step) and global_step > self._last_row_step:
            self._write_row(global_step, global_step)

    def _write_row(self, row_step: int, global_step: int) -> None:
        w, wall = self._window, self._wall_clock()
        elapsed = wall - w.start_wall_s
        self._last_row_step = row_step
        self.last_row = ProgressRow(
            global_step=row_step,
            episodes=self.episodes,
            sim_time_s=round(self.sim_time_s, 6),
            mean_return=sum(w.returns) / len(w.returns) if w.returns else None,
            collisions_per_1000s=_rate(w.collisions, w.sim_time_s),
            steps_per_s=round((global_step - w.start_step) / elapsed, 3) if elapsed > 0 else None,
            wall_time_s=round(wall, 3),
        )
        self._progress_log.write(self.last_row.row())
        applied = w.updates - w.skipped
        means = {k: (w.sums[k] / applied if applied else None) for k in _LEARNER_MEANS}
        self.last_learner_row = LearnerRow(
            global_step=row_step,
            updates=w.updates,
            skipped_fraction=w.skipped / w.updates if w.updates else None,
            wall_time_s=round(wall, 3),
            **means,
        )
        self._learner_log.write(self.last_learner_row.row())
        if self._stream is not None:
            self._stream.write("train", self.last_row.row())
            self._stream.write("learner", self.last_learner_row.row())
        self._window = _Window(global_step, wall)

    def recent_mean_return(self) -> float | None:
        """Mean return of this session's last (up to) 100 episodes."""
        return sum(self._recent) / len(self._recent) if self._recent else None

    def cumulative_collision_rate(self) -> float | None:
        """Collisions per 1000 s simulated over the whole run (all sessions)."""
        return _rate(self.collisions, self.sim_time_s)

    def close(self) -> None:
        """Close the files (idempotent)."""
        self._episodes_log.close()
        self._progress_log.close()
        self._learner_log.close()


@dataclass
class _Window:
    start_step: int
    start_wall_s: float
    returns: list[float] = field(default_factory=list)
    collisions: int = 0
    sim_time_s: float = 0.0
    updates: int = 0
    skipped: int = 0
    sums: defaultdict[str, float] = field(default_factory=lambda: defaultdict(float))


def _rate(collisions: int, sim_time_s: float) -> float | None:
    """Collisions per 1000 s of simulated time, ``None`` when no time was simulated."""
    return round(1000.0 * collisions / sim_time_s, 6) if sim_time_s > 0 else None
