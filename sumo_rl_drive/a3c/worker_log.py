"""``workers.csv``: one row per worker launch, where it ran and how it ended (both backends)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.messages import WorkerEnded, WorkerStarted
from sumo_rl_drive.report.csv_log import CsvLog

WORKER_COLUMNS = ("worker", "launch", "node", "pid", "start_wall_s", "end_wall_s", "exit")
"""``launch`` counts a slot's processes over the run (its seed derives from it); ``node``
is the host name (mp) or the Ray node id; ``exit``: ``ok`` (the budget was spent),
``stopped`` (the session ended first), ``signal N``, ``exit N`` or the worker's error."""


class WorkerLog:
    """Writes a launch's row when it ends (those still open at :meth:`close`: ``stopped``)."""

    def __init__(self, out_dir: Path, wall_clock: Callable[[], float]) -> None:
        self._log = CsvLog(out_dir / output_files.WORKERS, WORKER_COLUMNS)
        self._wall = wall_clock
        self._open: dict[tuple[int, int], tuple[WorkerStarted, float]] = {}

    def started(self, msg: WorkerStarted) -> None:
        self._open[(msg.slot, msg.launch)] = (msg, self._wall())

    def ended(self, msg: WorkerEnded) -> None:
        entry = self._open.pop((msg.slot, msg.launch), None)
        if entry is not None:
            self._write(*entry, msg.exit)

    def close(self) -> None:
        for start, wall in self._open.values():
            self._write(start, wall, "stopped")
        self._open.clear()
        self._log.close()

    def _write(self, start: WorkerStarted, start_wall: float, exit_: str) -> None:
        self._log.write(
            {
                "worker": start.slot,
                "launch": start.launch,
                "node": start.node,
                "pid": start.pid,
                "start_wall_s": round(start_wall, 3),
                "end_wall_s": round(self._wall(), 3),
                "exit": exit_,
            }
        )
