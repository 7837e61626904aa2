"""Plot episode length and return against global step for several training runs.

Usage: python scripts/compare_runs.py OUT.png RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

BIN = 50_000  # global steps per point


def main(out: Path, runs: list[Path]) -> None:
    fig = Figure(figsize=(11, 4))
    FigureCanvasAgg(fig)
    ax_len, ax_ret = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for run in runs:
        e = pd.read_csv(run / "episodes.csv")
        g = e.groupby(e["global_step"] // BIN * BIN).agg(
            steps=("steps", "mean"), ret=("return", "mean")
        )
        ax_len.plot(g.index, g["steps"] / 10.0, label=run.name)
        ax_ret.plot(g.index, g["ret"], label=run.name)
    ax_len.set(
        xlabel="global step",
        ylabel="mean episode length [s]",
        title="survival (200 s = time limit)",
    )
    ax_ret.set(xlabel="global step", ylabel="mean episode return (training reward)", title="return")
    for ax in (ax_len, ax_ret):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100)


if __name__ == "__main__":
    main(Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]])
