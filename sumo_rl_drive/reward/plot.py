"""Plot a reward spec: each term's evaluation function, and the risk map around the ego.

Uses matplotlib's object API with the Agg canvas (no pyplot, no display, thread-safe).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sumo_rl_drive.atomic import atomic_open
from sumo_rl_drive.output_files import check_output_file
from sumo_rl_drive.reward.functions import FUNCTIONS
from sumo_rl_drive.reward.items import ITEMS
from sumo_rl_drive.reward.spec import RewardSpec, RewardTerm

NOMINAL_RANGE: dict[str, tuple[float, float]] = {
    "speed_kmh": (0.0, 160.0),
    "lane_offset": (-1.2, 1.2),
}
"""Items with a natural plot range (widened only to show every target/threshold)."""

NON_NEGATIVE = frozenset({"speed_kmh", "risk", "leader_gap_m", "time_headway_s", "min_ttc_s"})
"""Items whose plot range is clipped at 0."""

RISK_X_M = (-60.0, 60.0)
"""[m] longitudinal extent of the risk heat map (x forward)."""
RISK_Y_M = (-7.0, 7.0)
"""[m] lateral extent of the risk heat map (y left)."""


def item_range(term: RewardTerm) -> tuple[float, float]:
    """A sensible plot range of the term's item, from its parameters.

    Targets and thresholds (``o*``, ``tau*``) ± 3√α_max; for items in
    :data:`NOMINAL_RANGE`, that range widened to include every target and threshold.
    """
    points = [
        v for k, v in term.params.items() if k.startswith(("o", "tau")) and isinstance(v, float)
    ]
    alphas = [
        float(a)
        for k, v in term.params.items()
        if k.startswith("alpha")
        for a in (v if isinstance(v, tuple) else (v,))
    ]
    width = 3.0 * math.sqrt(max(alphas))
    lo, hi = min(points) - width, max(points) + width
    if term.item in NOMINAL_RANGE:
        lo, hi = NOMINAL_RANGE[term.item]
        margin = 0.1 * (max(hi, *points) - min(lo, *points))
        lo = min(lo, min(points) - margin)
        hi = max(hi, max(points) + margin)
    if term.item in NON_NEGATIVE:
        lo = max(lo, 0.0)
    return lo, hi


def _plot_term(ax: Axes, k: int, term: RewardTerm) -> None:
    lo, hi = item_range(term)
    f = np.linspace(lo, hi, 801)
    e = FUNCTIONS[term.function].array(f, **term.params)
    ax.plot(f, e)
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlim(lo, hi)
    ax.set_title(f"e{k}: {term.item} ({term.function})", fontsize=9)
    ax.set_xlabel(f"{term.item} [{ITEMS[term.item].unit}]")
    ax.set_ylabel(f"e{k}")
    ax.grid(True, alpha=0.3)


def _plot_risk_map(fig: Figure, ax: Axes, k: int, term: RewardTerm) -> None:
    x = np.linspace(*RISK_X_M, 241)
    y = np.linspace(*RISK_Y_M, 141)
    xx, yy = np.meshgrid(x, y)
    risk = np.exp(-(xx**2 / 400.0 + yy**2 / 3.0))
    e = FUNCTIONS[term.function].array(risk, **term.params)
    mesh = ax.pcolormesh(xx, yy, e, shading="auto", vmin=0.0, vmax=1.0, cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"e{k}")
    ax.plot([0.0], [0.0], marker=">", color="red", markersize=8, label="ego")
    ax.set_title(f"e{k}(risk) of one other car at (x, y)", fontsize=9)
    ax.set_xlabel("x forward [m]")
    ax.set_ylabel("y left [m]")


def plot_reward(spec: RewardSpec, out: Path) -> Path:
    """Draw every term of ``spec`` (and the risk heat map if it has a risk term) to ``out``.

    The PNG is written atomically (temp file in the same directory, then ``os.replace``).
    Returns ``out``. ``out`` is checked first (one-line :class:`ConfigError`).
    """
    out = check_output_file(out, "--out")
    risk_terms = [(k, t) for k, t in enumerate(spec.terms) if t.item == "risk"]
    n = len(spec.terms) + (1 if risk_terms else 0)
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.2 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for k, term in enumerate(spec.terms):
        _plot_term(axes[k], k, term)
    if risk_terms:
        _plot_risk_map(fig, axes[len(spec.terms)], *risk_terms[0])
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(f"reward {spec.name!r} (γ = {spec.gamma:g})")

    with atomic_open(out) as fh:
        fig.savefig(fh, format="png", dpi=100)
    return out
