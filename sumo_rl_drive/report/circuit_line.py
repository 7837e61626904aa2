"""The circuit figure (paper Fig. 8): the ego's line through a hairpin and an S-curve.

``report DIR`` on an evaluation of a circuit draws ``circuit_line.png``: two panels, the
course's tightest hairpin and its first S-curve (both found on the road's curvature),
with the track edges and the ego's positions every 0.5 s of episode 0's last pass,
coloured by speed. It also returns the ego's lateral offset at the hairpin's apex (the
point of the largest curvature), + toward the inside of the turn, which ``report``
prints beside the figure.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from sumo_rl_drive.sim.road import RoadGeometry

CURVE_MIN_K = 1e-3  # |curvature| above this counts as a curve [1/m] (R < 1 km)
HAIRPIN_MAX_R_M = 25.0
HAIRPIN_MIN_TURN = math.radians(150.0)
MARK_EVERY_S = 0.5
MARGIN_M = 60.0  # track shown before and after a feature [m]


class Feature(NamedTuple):
    """A stretch of the course [m along the centreline] and the position of its apex."""

    name: str
    start: float
    end: float
    apex: float


def course_features(g: RoadGeometry) -> list[Feature]:
    """The tightest hairpin and the first S-curve of the course (either may be missing)."""
    s, k = g.curvature_table(spacing=1.0)
    curved = np.abs(k) > CURVE_MIN_K
    runs: list[tuple[int, int]] = []  # [first, last] index of each same-sign curve
    i = 0
    while i < len(s):
        if not curved[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(s) and curved[j + 1] and np.sign(k[j + 1]) == np.sign(k[i]):
            j += 1
        runs.append((i, j))
        i = j + 1
    ds = g.length / len(s)
    features: list[Feature] = []
    hairpins = [
        (a, b)
        for a, b in runs
        if 1 / np.abs(k[a : b + 1]).max() <= HAIRPIN_MAX_R_M
        and abs(k[a : b + 1].sum() * ds) >= HAIRPIN_MIN_TURN
    ]
    if hairpins:
        a, b = max(hairpins, key=lambda r: np.abs(k[r[0] : r[1] + 1]).max())
        apex = a + int(np.argmax(np.abs(k[a : b + 1])))
        features.append(Feature("hairpin", s[a], s[b], s[apex]))
    for (a1, b1), (a2, b2) in zip(runs, runs[1:], strict=False):
        if a2 - b1 <= 3 and np.sign(k[a1]) != np.sign(k[a2]):
            features.append(Feature("S-curve", s[a1], s[b2], s[b1]))
            break
    return features


def apex_offset_m(g: RoadGeometry, ego: pd.DataFrame, feature: Feature) -> float:
    """The ego's lateral offset from the centreline where it passes the apex [m], + to the
    inside of the turn (``ego``: one pass, columns x, y)."""
    proj = [g.project(x, y) for x, y in zip(ego["x"], ego["y"], strict=True)]
    nearest = min(proj, key=lambda p: abs(g.ring_delta(feature.apex, p.s)))
    inside = math.copysign(1.0, g.curvature(feature.apex))
    return inside * nearest.d


def plot_circuit_line(
    traj: pd.DataFrame, g: RoadGeometry, out: Path, title: str
) -> tuple[Path | None, dict[str, float]]:
    """Draw the figure; returns the PNG (None if the course has neither feature or the ego
    never passed them) and the apex offsets by feature name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    features = course_features(g)
    ego = traj[(traj["is_ego"] == 1) & (traj["episode"] == traj["episode"].min())]
    panels = [(f, _last_pass(ego, g, f)) for f in features]
    panels = [(f, p) for f, p in panels if not p.empty]
    if not panels:
        return None, {}
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 6.0), squeeze=False)
    offsets: dict[str, float] = {}
    scatter = None
    marked = [p.iloc[:: max(int(round(MARK_EVERY_S / _dt(p))), 1)] for _, p in panels]
    speeds = pd.concat([m["speed_kmh"] for m in marked])
    scale = {"vmin": float(speeds.min()), "vmax": float(speeds.max())}  # one for all panels
    for ax, (feature, passed), marks in zip(axes[0], panels, marked, strict=True):
        _draw_edges(ax, g, feature)
        scatter = ax.scatter(marks["x"], marks["y"], c=marks["speed_kmh"], cmap="viridis",
                             s=18, zorder=3, **scale)  # fmt: skip
        offsets[feature.name] = apex_offset_m(g, passed, feature)
        ax.set_title(f"{feature.name}: {offsets[feature.name]:+.1f} m at the apex (+ inside)")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    assert scatter is not None
    fig.colorbar(scatter, ax=axes[0].tolist(), label="speed [km/h]")
    fig.suptitle(f"{title} (ego every {MARK_EVERY_S:g} s)")
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out, offsets


def _last_pass(ego: pd.DataFrame, g: RoadGeometry, f: Feature) -> pd.DataFrame:
    """The rows of the ego's last pass through ``f`` and its margins."""
    lo, hi = f.start - MARGIN_M, f.end + MARGIN_M
    span = (hi - lo) % g.length
    inside = ((ego["ring_s"] - lo) % g.length) <= span
    rows = ego[inside]
    if rows.empty:
        return rows
    t = rows["t"].to_numpy()
    breaks = np.flatnonzero(np.diff(t) > 2 * _dt(rows)) + 1
    first = breaks[-1] if breaks.size else 0
    return rows.iloc[first:]


def _dt(rows: pd.DataFrame) -> float:
    t = rows["t"].to_numpy()
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.1


def _draw_edges(ax: object, g: RoadGeometry, f: Feature) -> None:
    s = np.arange(f.start - MARGIN_M, f.end + MARGIN_M, 1.0)
    for d in (g.half_width, -g.half_width):
        pts = np.array([g.point_at(float(v), d)[:2] for v in s])
        ax.plot(pts[:, 0], pts[:, 1], color="0.3", lw=1.2)  # type: ignore[attr-defined]
    centre = np.array([g.point_at(float(v), 0.0)[:2] for v in s])
    ax.plot(centre[:, 0], centre[:, 1], color="0.7", lw=0.8, ls="--")  # type: ignore[attr-defined]
