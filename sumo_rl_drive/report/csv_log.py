"""Append-only CSV reports with a fixed schema, flushed row by row.

A killed run leaves at most one torn last line, which :func:`repair_csv` drops (together
with the rows a resumed run will produce again) before the run continues appending.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

from sumo_rl_drive.atomic import atomic_write_text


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
