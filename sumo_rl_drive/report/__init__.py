"""Reports: append-only CSVs with fixed columns, and PNG plots of runs and evaluations.

``plot_training`` is imported on first use, so that processes which only write CSVs (the
trainer's workers import this package indirectly) do not load matplotlib.
"""

from __future__ import annotations

from typing import Any

from sumo_rl_drive.report.csv_log import CsvLog, repair_csv

__all__ = ["CsvLog", "plot_training", "repair_csv"]


def __getattr__(name: str) -> Any:
    if name == "plot_training":
        from sumo_rl_drive.report.plots import plot_training

        return plot_training
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
