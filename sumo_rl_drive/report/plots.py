"""Training plots from a run directory's CSVs (Agg backend, no pyplot global state).

- ``return.png``: every episode's return over the global step at which it ended, with a
  rolling mean (window: a tenth of the episodes, between 1 and 100).
- ``collisions.png``: collisions per 1000 s of simulated time per progress window.

Each PNG is written to a temp file in ``run_dir`` and moved into place, so a reader never
sees half a file. A missing or empty CSV gives a plot that says so.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sumo_rl_drive.atomic import atomic_open
from sumo_rl_drive.output_files import COLLISIONS_PNG, EPISODES, PROGRESS, RETURN_PNG


def plot_training(run_dir: str | Path) -> list[Path]:
    """Write ``return.png`` and ``collisions.png`` into ``run_dir``; returns their paths.

    Raises:
        FileNotFoundError: ``run_dir`` is not a directory.
    """
    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(f"{run}: not a run directory")
    return [_plot_returns(run), _plot_collisions(run)]


def _read(path: Path) -> pd.DataFrame:
    """The CSV's complete rows (a torn last line is skipped), or an empty frame."""
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame()
    try:
        return pd.read_csv(path, on_bad_lines="skip")
    except pd.errors.EmptyDataError:
        return pd.DataFrame()


def _plot_returns(run: Path) -> Path:
    df = _read(run / EPISODES)
    fig, ax = _figure()
    if {"global_step", "return"} <= set(df.columns) and len(df):
        df = df.sort_values("global_step")
        window = max(1, min(100, len(df) // 10))
        ax.scatter(df["global_step"], df["return"], s=4, alpha=0.3, label="episode")
        rolling = df["return"].rolling(window, min_periods=1).mean()
        ax.plot(df["global_step"], rolling, color="C1", label=f"rolling mean ({window})")
        ax.legend(loc="best")
    else:
        _no_data(ax)
    ax.set(xlabel="global step", ylabel="episode return", title="Return")
    return _save(fig, run / RETURN_PNG)


def _plot_collisions(run: Path) -> Path:
    df = _read(run / PROGRESS)
    fig, ax = _figure()
    if {"global_step", "collisions_per_1000s"} <= set(df.columns) and len(df):
        ax.plot(df["global_step"], df["collisions_per_1000s"], marker=".", color="C3")
        ax.set_ylim(bottom=0.0)
    else:
        _no_data(ax)
    ax.set(xlabel="global step", ylabel="collisions per 1000 s simulated", title="Collisions")
    return _save(fig, run / COLLISIONS_PNG)


def _figure() -> tuple[Figure, Axes]:
    fig = Figure(figsize=(7.0, 4.0), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.grid(True, alpha=0.3)
    return fig, ax


def _no_data(ax: Axes) -> None:
    ax.text(0.5, 0.5, "no data yet", ha="center", va="center", transform=ax.transAxes)


def _save(fig: Figure, path: Path) -> Path:
    with atomic_open(path) as f:
        fig.savefig(f, format="png")
    return path
