"""Training plots from a run directory's CSVs (Agg backend, no pyplot global state).

- ``return.png``: every episode's return over the global step at which it ended, with a
  rolling mean (window: a tenth of the episodes, between 1 and 100).
- ``collisions.png``: collisions per 1000 s of simulated time per progress window.
- both with the periodic evaluations' curves (``evaluations.csv``) per scenario;
- ``learner.png``: the learner's curves (``learner.csv``): losses, entropy, value
  estimate, gradient norms, skipped updates.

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
from sumo_rl_drive.output_files import (
    COLLISIONS_PNG,
    EPISODES,
    EVALUATIONS,
    LEARNER,
    LEARNER_PNG,
    PROGRESS,
    RETURN_PNG,
)


def plot_training(run_dir: str | Path) -> list[Path]:
    """Write ``return.png`` and ``collisions.png`` (with the periodic evaluations' curves
    where ``evaluations.csv`` exists) and, where ``learner.csv`` exists, ``learner.png``
    into ``run_dir``; returns their paths.

    Raises:
        FileNotFoundError: ``run_dir`` is not a directory.
    """
    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(f"{run}: not a run directory")
    evals = _read(run / EVALUATIONS)
    paths = [_plot_returns(run, evals), _plot_collisions(run, evals)]
    if (run / LEARNER).is_file():
        paths.append(_plot_learner(run))
    return paths


def _read(path: Path) -> pd.DataFrame:
    """The CSV's complete rows (a torn last line is skipped), or an empty frame."""
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame()
    try:
        return pd.read_csv(path, on_bad_lines="skip")
    except pd.errors.EmptyDataError:
        return pd.DataFrame()


def _plot_evaluations(ax: Axes, evals: pd.DataFrame, column: str) -> None:
    """The periodic evaluations' ``column`` per scenario, over the global step."""
    if not ({"global_step", "scenario", column} <= set(evals.columns) and len(evals)):
        return
    for k, (name, g) in enumerate(evals.groupby("scenario", sort=True)):
        g = g.sort_values("global_step")
        label = f"evaluation: {name} ({int(g['episodes'].iloc[-1])} episodes, new seeds)"
        ax.plot(g["global_step"], g[column], marker="o", ms=4, color=f"C{k + 4}", label=label)
    ax.legend(loc="best", fontsize="small")


def _plot_learner(run: Path) -> Path:
    df = _read(run / LEARNER)
    fig = Figure(figsize=(11.0, 6.5), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    panels = (
        ("policy_loss", "policy loss per step"),
        ("value_loss", "value loss per step"),
        ("entropy", "policy entropy [nats]"),
        ("value_mean", "mean value estimate V(s)"),
        ("actor_grad_norm", "gradient norm before clipping"),
        ("skipped_fraction", "updates skipped (non-finite)"),
    )
    for k, (column, title) in enumerate(panels):
        ax = fig.add_subplot(2, 3, k + 1)
        ax.grid(True, alpha=0.3)
        if {"global_step", column} <= set(df.columns) and df[column].notna().any():
            ax.plot(df["global_step"], df[column], marker=".", label=column.split("_")[0])
            if column == "actor_grad_norm" and "critic_grad_norm" in df:
                ax.plot(df["global_step"], df["critic_grad_norm"], marker=".", label="critic")
                ax.legend(loc="best", fontsize="small")
        else:
            _no_data(ax)
        ax.set(xlabel="global step", title=title)
    return _save(fig, run / LEARNER_PNG)


def _plot_returns(run: Path, evals: pd.DataFrame) -> Path:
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
    _plot_evaluations(ax, evals, "mean_return")
    ax.set(xlabel="global step", ylabel="episode return", title="Return")
    return _save(fig, run / RETURN_PNG)


def _plot_collisions(run: Path, evals: pd.DataFrame) -> Path:
    df = _read(run / PROGRESS)
    fig, ax = _figure()
    if {"global_step", "collisions_per_1000s"} <= set(df.columns) and len(df):
        ax.plot(
            df["global_step"], df["collisions_per_1000s"], marker=".", color="C3", label="training"
        )
        ax.set_ylim(bottom=0.0)
    else:
        _no_data(ax)
    _plot_evaluations(ax, evals, "collisions_per_1000s")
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


def compare_runs(run_dirs: list[Path], out: Path, bin_steps: int = 50_000) -> pd.DataFrame:
    """Several runs' learning curves in one plot: the mean return of the episodes that
    ended in each ``bin_steps`` window of global steps, one line per run (labelled by its
    folder name). Writes ``out`` (PNG) and the same table beside it as CSV; returns the
    table (index: the bin's last global step, a column per run). A ``.csv`` file among
    ``run_dirs`` is such a table, written before: its runs join the plot as they were
    (to compare new runs with runs whose folders are gone).

    Raises:
        FileNotFoundError: a folder has no ``episodes.csv`` with episodes in it.
        ValueError: a ``.csv`` is not such a table, or two runs have one name.
    """
    curves: dict[str, pd.Series] = {}
    for run in run_dirs:
        if run.suffix.lower() == ".csv" and run.is_file():
            saved = _read(run)
            if "global_step" not in saved.columns or len(saved.columns) < 2:
                raise ValueError(f"{run}: not a --compare table (a global_step column, a run's)")
            named = {str(c): saved.set_index("global_step")[c] for c in saved.columns
                     if c != "global_step"}  # fmt: skip
        else:
            df = _read(run / EPISODES)
            if not ({"global_step", "return"} <= set(df.columns) and len(df)):
                raise FileNotFoundError(f"{run}: no episodes in {EPISODES}")
            bins = ((df["global_step"] - 1) // bin_steps + 1) * bin_steps
            named = {run.name: df.groupby(bins)["return"].mean()}
        for name, curve in named.items():
            if name in curves:
                raise ValueError(f"{run}: a second run named {name!r}")
            curves[name] = curve
    table = pd.DataFrame(curves)
    table.index.name = "global_step"
    fig, ax = _figure()
    for i, name in enumerate(table.columns):  # past the 10 colours, another line style
        style = ("-", "--", ":", "-.")[i // 10 % 4]
        ax.plot(table.index, table[name], marker=".", linestyle=style, label=name)
    if len(table.columns) > 8:  # beside the plot, where it hides no curve
        fig.set_size_inches(10.0, 5.0)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    else:
        ax.legend(loc="best", fontsize="small")
    ax.set(
        xlabel="global step",
        ylabel=f"mean episode return per {bin_steps:,} steps",
        title="Learning curves",
    )
    _save(fig, out)
    with atomic_open(out.with_suffix(".csv"), "w") as f:
        table.to_csv(f, float_format="%.3f")
    return table
