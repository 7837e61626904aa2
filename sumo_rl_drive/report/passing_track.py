"""The passing track (like the paper's overtaking figure) and a frame strip of one overtake;
the same two pictures of the end of the worst episode.

All are drawn from an evaluation folder's ``trajectory.csv``: the ego and the nearby
cars at 1 s intervals along the unrolled ring, lanes drawn, speed shown by colour.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sumo_rl_drive.atomic import atomic_open
from sumo_rl_drive.units import KMH_PER_MS


def _save(fig: Figure, out: Path) -> Path:
    FigureCanvasAgg(fig)
    with atomic_open(out) as f:
        fig.savefig(f, format="png", dpi=110)
    return out


def first_overtake(traj: pd.DataFrame) -> tuple[int, float] | None:
    """(episode, time [s]) of the first change from the traveling to the passing lane."""
    ego = traj[traj["is_ego"] == 1].sort_values(["episode", "t"])
    for ep, g in ego.groupby("episode"):
        lanes = g["lane"].to_numpy()
        idx = np.flatnonzero((lanes[1:] == 1) & (lanes[:-1] == 0))
        if idx.size:
            return int(ep), float(g["t"].iloc[idx[0] + 1])
    return None


def episode_end(traj: pd.DataFrame, episode: int) -> float:
    """The time of an episode's last step [s]."""
    return float(traj.loc[traj["episode"] == episode, "t"].max())


def plot_passing_track(
    traj: pd.DataFrame, out: Path, ring_length: float, window_s: float = 16.0
) -> Path | None:
    """Draw the ego and cars within 200 m every 1 s around the first lane change."""
    found = first_overtake(traj)
    if found is None:
        return None
    ep, t_change = found
    title = f"passing track, episode {ep}, 1 s intervals around t = {t_change:.1f} s"
    return plot_track(traj, out, ring_length, ep, t_change, window_s, title)


def plot_track(
    traj: pd.DataFrame,
    out: Path,
    ring_length: float,
    ep: int,
    t_change: float,
    window_s: float,
    title: str,
) -> Path | None:
    """The ego and cars within 200 m every 1 s of episode ``ep``, ``window_s`` around
    ``t_change`` [s]."""
    g = traj[
        (traj["episode"] == ep)
        & (traj["t"] >= t_change - window_s / 2)
        & (traj["t"] <= t_change + window_s / 2)
    ]
    g = g[np.isclose(g["t"] % 1.0, 0.0, atol=1e-6) | np.isclose(g["t"] % 1.0, 1.0, atol=1e-6)]
    ego = g[g["is_ego"] == 1]
    if ego.empty:
        return None
    s0 = float(ego["ring_s"].iloc[0])

    def unroll(s: pd.Series) -> np.ndarray:
        return ((s.to_numpy() - s0 + ring_length / 2) % ring_length) - ring_length / 2

    fig = Figure(figsize=(11, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    for y in (-3.5, 0.0, 3.5):
        ax.axhline(y, color="0.3", lw=1.5 if y else 0.8, ls="-" if y else "--")
    speed: dict[str, Any] = {"cmap": "viridis", "vmin": 60, "vmax": 140}  # colour: km/h
    cars = g[g["is_ego"] == 0]
    sc = ax.scatter(unroll(cars["ring_s"]), cars["lateral_m"], c=cars["speed_kmh"], **speed,
                    marker="s", s=28, alpha=0.55, label="other cars")  # fmt: skip
    ax.scatter(unroll(ego["ring_s"]), ego["lateral_m"], c=ego["speed_kmh"], **speed,
               marker="o", s=70, edgecolors="red", linewidths=1.5, label="ego")  # fmt: skip
    for x, y, v in zip(unroll(ego["ring_s"]), ego["lateral_m"], ego["speed_kmh"], strict=False):
        ax.annotate(
            f"{v:.0f}", (x, y), textcoords="offset points", xytext=(0, 8), fontsize=7, ha="center"
        )
    fig.colorbar(sc, ax=ax, label="speed [km/h]")
    ax.set_xlabel("distance along the ring from the ego's first position [m]")
    ax.set_ylabel("lateral offset [m] (+ left)")
    ax.set_ylim(-5, 5)
    ax.set_title(f"{title} (ego speed labelled in km/h)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return _save(fig, out)


def frame_strip(
    traj: pd.DataFrame,
    net_file: Path,
    out: Path,
    frames: int = 6,
    spacing_s: float = 2.0,
    at: tuple[int, float] | None = None,
) -> Path | None:
    """A vertical strip of env-renderer frames around the first lane change (or around
    ``at`` = (episode, time [s]))."""
    from PIL import Image

    from sumo_rl_drive.env.render import draw_frame
    from sumo_rl_drive.sim.bridge import CarState
    from sumo_rl_drive.sim.cars import front_of
    from sumo_rl_drive.sim.road import road_geometry
    from sumo_rl_drive.vehicle.model import VehicleParams, VehicleState

    found = first_overtake(traj) if at is None else at
    if found is None:
        return None
    ep, t_change = found
    geometry = road_geometry(net_file)
    g = traj[traj["episode"] == ep]
    ego_all = g[g["is_ego"] == 1].set_index("t").sort_index()
    images = []
    for k in range(frames):
        t = round(t_change + (k - frames // 2) * spacing_s, 1)
        if t not in ego_all.index:
            continue
        e = ego_all.loc[t]
        prev_t = round(t - 0.1, 1)
        if prev_t in ego_all.index:
            p = ego_all.loc[prev_t]
            yaw = math.atan2(e["y"] - p["y"], e["x"] - p["x"])
        else:
            yaw = geometry.point_at(e["ring_s"])[2]
        ego = VehicleState(float(e["x"]), float(e["y"]), yaw, float(e["speed_kmh"]) / KMH_PER_MS)
        cars = {}
        for _, c in g[(np.isclose(g["t"], t)) & (g["is_ego"] == 0)].iterrows():
            h = geometry.point_at(c["ring_s"])[2]
            fx, fy = front_of(c["x"], c["y"], h)
            cars[c["vehicle"]] = CarState(fx, fy, h, c["speed_kmh"] / KMH_PER_MS, int(c["lane"]))
        images.append(draw_frame(geometry, ego, VehicleParams(), cars))
    if not images:
        return None
    strip = np.concatenate(
        [np.pad(im, ((0, 4), (0, 0), (0, 0)), constant_values=255) for im in images]
    )
    with atomic_open(out) as f:
        Image.fromarray(strip).save(f, format="png")
    return out
