"""``train --tensorboard``: the CSVs' scalars as a TensorBoard event stream too.

Written with torch's ``SummaryWriter`` into ``RUN/tensorboard/``, at the same global steps
as the CSV rows: ``train/*`` (progress.csv), ``learner/*`` (learner.csv) and
``eval/SCENARIO/*`` (evaluations.csv). A resumed run writes into the same folder and
purges what the earlier session logged after the step of the checkpoint it resumes from, so the
stream continues where the CSVs do. Needs the optional ``tensorboard`` package
(``pip install -e '.[tensorboard]'``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sumo_rl_drive import output_files
from sumo_rl_drive.errors import ConfigError


def require_tensorboard() -> None:
    """Raise a one-line :class:`ConfigError` unless ``tensorboard`` can be imported."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        raise ConfigError(
            "--tensorboard: the tensorboard package is not installed "
            "(pip install -e '.[tensorboard]')"
        ) from None


class ScalarStream:
    """Appends rows of scalars to the run's event stream."""

    def __init__(self, out_dir: Path, start_step: int) -> None:
        require_tensorboard()
        from torch.utils.tensorboard import SummaryWriter

        log_dir = out_dir / output_files.TENSORBOARD
        self._writer: Any = SummaryWriter(
            log_dir=str(log_dir), purge_step=start_step + 1 if start_step > 0 else None
        )

    def write(self, prefix: str, row: Mapping[str, object], skip: tuple[str, ...] = ()) -> None:
        """``prefix/column`` for every finite number of ``row`` at its ``global_step``."""
        step = int(row["global_step"])  # type: ignore[call-overload]
        for name, value in row.items():
            if name == "global_step" or name in skip or isinstance(value, bool):
                continue
            if isinstance(value, int | float) and math.isfinite(value):
                self._writer.add_scalar(f"{prefix}/{name}", value, step)
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()
