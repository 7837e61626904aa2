"""Append-only CSV reports with a fixed schema, flushed row by row.

A killed run leaves at most one torn last line, which :func:`repair_csv` drops (together
with the rows a resumed run will produce again) before the run continues appending.
"""

from __future__ import annotations

import csv
import io
import os
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from sumo_rl_drive.atomic import atomic_write_text

EPISODES_NAME = "episodes.csv"
PROGRESS_NAME = "progress.csv"

EPISODE_COLUMNS: tuple[str, ...] = (
    "worker",
    "episode",
    "global_step",
    "steps",
    "sim_time_s",
    "return",
    "end",
    "collisions",
    "mean_speed_kmh",
    "wall_time_s",
)
"""``episodes.csv``: one row per finished episode (times in s, speed in km/h)."""

PROGRESS_COLUMNS: tuple[str, ...] = (
    "global_step",
    "episodes",
    "sim_time_s",
    "mean_return",
    "collisions_per_1000s",
    "steps_per_s",
    "wall_time_s",
)
"""``progress.csv``: one row per reporting window (cumulative counts and times, window rates)."""


class CsvLog:
    """Appends dict rows with exactly ``columns`` to ``path``; header written once.

    Every row is flushed to the OS (and fsynced if ``fsync``) before :meth:`write` returns.
    Opening an existing file checks that its header is ``columns``.
    """

    def __init__(self, path: str | Path, columns: Sequence[str], fsync: bool = False) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        self._fsync = fsync
        existing = read_header(self.path)
        if existing is not None and existing != self.columns:
            raise ValueError(
                f"{self.path}: header {list(existing)} differs from {list(self.columns)}"
            )
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(
            self._file, fieldnames=self.columns, extrasaction="raise", lineterminator="\n"
        )
        if existing is None:
            self._writer.writeheader()
            self._flush()

    def write(self, row: Mapping[str, object]) -> None:
        """Append one row; its keys must be exactly the columns (``None`` -> empty field)."""
        if set(row) != set(self.columns):
            missing = sorted(set(self.columns) - set(row))
            extra = sorted(set(row) - set(self.columns))
            raise ValueError(
                f"{self.path.name}: row keys differ (missing {missing}, extra {extra})"
            )
        self._writer.writerow(row)
        self._flush()

    def _flush(self) -> None:
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file (idempotent)."""
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> CsvLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_header(path: Path) -> tuple[str, ...] | None:
    """The header of a CSV file, or ``None`` if it is missing or has no complete header."""
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as f:
        first = f.readline()
    if not first.endswith("\n"):
        return None
    return tuple(next(csv.reader([first])))


def repair_csv(path: str | Path, columns: Sequence[str], max_global_step: int) -> int:
    """Make ``path`` fit for appending after a resume from ``max_global_step``.

    Drops a torn last line (no newline, or the wrong number of fields) and every row whose
    ``global_step`` exceeds ``max_global_step``; rewrites the file atomically. A missing
    file or one without a complete header is left for :class:`CsvLog` to (re)create.

    Returns:
        The number of data rows kept.

    Raises:
        ValueError: the header is not ``columns``.
    """
    path = Path(path)
    columns = tuple(columns)
    header = read_header(path)
    if header is None:
        path.unlink(missing_ok=True)
        return 0
    if header != columns:
        raise ValueError(f"{path}: header {list(header)} differs from {list(columns)}")
    step_col = columns.index("global_step")
    text = path.read_text(encoding="utf-8")
    whole = text[: text.rfind("\n") + 1]  # a torn last line has no newline yet
    kept: list[list[str]] = []
    for fields in list(csv.reader(io.StringIO(whole)))[1:]:
        if len(fields) != len(columns):
            continue
        try:
            step = int(float(fields[step_col]))
        except ValueError:
            continue
        if step <= max_global_step:
            kept.append(fields)
    buf = io.StringIO(newline="")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(kept)
    atomic_write_text(path, buf.getvalue())
    return len(kept)


def last_value(path: str | Path, column: str) -> str | None:
    """The ``column`` field of the last complete data row of ``path`` (``None`` if none)."""
    path = Path(path)
    if read_header(path) is None:
        return None
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return rows[-1].get(column) if rows else None


class TrainingReport:
    """Writes ``episodes.csv`` and ``progress.csv`` of a training run from worker records.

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
    ) -> None:
        out = Path(out_dir)
        self.report_every = report_every
        self.episodes = episodes
        self.collisions = collisions
        self.sim_time_s = sim_time_s
        self._wall_clock = wall_clock
        self.last_row: dict[str, object] | None = None
        self._recent: deque[float] = deque(maxlen=100)
        self._last_row_step = global_step
        self._window = _Window(global_step, wall_clock())
        self._episodes_log = CsvLog(out / EPISODES_NAME, EPISODE_COLUMNS)
        self._progress_log = CsvLog(out / PROGRESS_NAME, PROGRESS_COLUMNS)

    def episode(
        self,
        *,
        worker: int,
        global_step: int,
        steps: int,
        sim_time_s: float,
        ret: float,
        end: str,
        collisions: int,
        mean_speed_kmh: float,
    ) -> None:
        """Record a finished episode (``sim_time_s`` [s], ``mean_speed_kmh`` [km/h])."""
        self.episodes += 1
        self.collisions += collisions
        self._recent.append(ret)
        self._window.returns.append(ret)
        self._window.collisions += collisions
        self._episodes_log.write(
            {
                "worker": worker,
                "episode": self.episodes,
                "global_step": global_step,
                "steps": steps,
                "sim_time_s": round(sim_time_s, 6),
                "return": ret,
                "end": end,
                "collisions": collisions,
                "mean_speed_kmh": mean_speed_kmh,
                "wall_time_s": round(self._wall_clock(), 3),
            }
        )

    def add_sim_time(self, seconds: float) -> None:
        """Count simulated time covered by the workers' steps [s]."""
        self.sim_time_s += seconds
        self._window.sim_time_s += seconds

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
        self.last_row = {
            "global_step": row_step,
            "episodes": self.episodes,
            "sim_time_s": round(self.sim_time_s, 6),
            "mean_return": sum(w.returns) / len(w.returns) if w.returns else None,
            "collisions_per_1000s": _rate(w.collisions, w.sim_time_s),
            "steps_per_s": round((global_step - w.start_step) / elapsed, 3)
            if elapsed > 0
            else None,
            "wall_time_s": round(wall, 3),
        }
        self._progress_log.write(self.last_row)
        self._window = _Window(global_step, wall)

    def recent_mean_return(self) -> float | None:
        """Mean return of this session's last (up to) 100 episodes."""
        return sum(self._recent) / len(self._recent) if self._recent else None

    def cumulative_collision_rate(self) -> float | None:
        """Collisions per 1000 s simulated over the whole run (all sessions)."""
        return _rate(self.collisions, self.sim_time_s)

    def close(self) -> None:
        """Close both files (idempotent)."""
        self._episodes_log.close()
        self._progress_log.close()


@dataclass
class _Window:
    start_step: int
    start_wall_s: float
    returns: list[float] = field(default_factory=list)
    collisions: int = 0
    sim_time_s: float = 0.0


def _rate(collisions: int, sim_time_s: float) -> float | None:
    """Collisions per 1000 s of simulated time, ``None`` when no time was simulated."""
    return round(1000.0 * collisions / sim_time_s, 6) if sim_time_s > 0 else None
