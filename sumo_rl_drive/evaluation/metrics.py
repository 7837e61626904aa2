"""Behaviour metrics of one evaluation episode, computed from its recorded trajectory.

Inputs are two tables (pandas DataFrames) recorded every step:

- ``ego``: ``t`` [s], ``reward``, ``speed_kmh``, ``lane`` (0 traveling, 1 passing),
  ``lane_offset`` (p), ``leader_gap_m`` (inf if no leader), ``accel`` (the ego's actual
  longitudinal acceleration [m/s²]), ``collision`` and ``offroad`` (bool), ``ring_s`` [m]
  (the ego's centre);
- ``cars``: ``t``, ``vehicle``, ``ring_s`` (centre), ``lane``, ``speed`` [m/s] and
  ``desired`` (the car's cruising speed this episode [m/s]) for the cars near the ego.

Safety margins (to the leader: the nearest car ahead in the ego's lane): the time
headway is the bumper gap over the ego's speed, the time-to-collision the gap over the
closing speed (only while closing by at least 0.1 m/s). Held up: a car behind the ego in
the ego's lane (within the 200 m the bridge reports) that drives under its cruising speed.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sumo_rl_drive.sim.cars import CAR_LENGTH_M
from sumo_rl_drive.units import KMH_PER_MS

METRIC_COLUMNS = [
    "sim_time_s",
    "return",
    "collisions",
    "collisions_per_1000s",
    "offroad",
    "mean_speed_kmh",
    "traveling_lane_share",
    "lane_changes",
    "overtakes",
    "lane_change_gap_m",
    "mean_abs_jerk",
    "min_headway_s",
    "min_ttc_s",
    "held_up_veh_s",
    "laps",
    "best_lap_s",
    "mean_lap_s",
]
#: The ego counts as "at its lane centre" within this distance in p (0.1 = 0.35 m).
CENTRE_BAND_P = 0.1
#: A car counts as passed when it goes from ahead to behind within this range [m].
PASS_RANGE_M = 50.0
#: The ego closes on its leader when faster by at least this [m/s] (0.36 km/h): slower
#: closing gives times-to-collision of hours, rounding noise of equal speeds.
CLOSING_MIN_MS = 0.1
#: A car behind the ego is held up below its cruising speed minus this [m/s] (1 km/h).
HELD_UP_MARGIN_MS = 1.0 / KMH_PER_MS


def lane_change_starts(ego: pd.DataFrame) -> list[int]:
    """Row positions where a change from the traveling to the passing lane starts.

    The start is the last step before the lane crossing at which the ego was still at
    the traveling lane's centre (|p + 0.5| ≤ ``CENTRE_BAND_P``); if it never was since
    it last entered the traveling lane, the first step of that stay.
    """
    lanes = ego["lane"].to_numpy()
    p = ego["lane_offset"].to_numpy()
    starts = []
    for i in np.flatnonzero((lanes[1:] == 1) & (lanes[:-1] == 0)) + 1:
        j = i - 1
        while j > 0 and abs(p[j] + 0.5) > CENTRE_BAND_P and lanes[j - 1] == 0:
            j -= 1
        starts.append(int(j))
    return starts


def count_overtakes(ego: pd.DataFrame, cars: pd.DataFrame, ring_length: float) -> int:
    """Traveling-lane cars that went from ahead of the ego to behind it."""
    if cars.empty:
        return 0
    ego_s = ego.set_index("t")["ring_s"]
    tl = cars[cars["lane"] == 0].join(ego_s.rename("ego_s"), on="t")
    half = ring_length / 2
    tl = tl.assign(delta=(tl["ring_s"] - tl["ego_s"] + half) % ring_length - half)
    passes = 0
    for _, g in tl.sort_values("t").groupby("vehicle"):
        d = g["delta"].to_numpy()
        near = np.abs(d) < PASS_RANGE_M
        passes += int(np.sum((d[:-1] > 0) & (d[1:] <= 0) & near[:-1] & near[1:]))
    return passes


def safety_margins(
    ego: pd.DataFrame, cars: pd.DataFrame, ring_length: float, half_lengths: float, dt: float
) -> dict[str, float]:
    """``min_headway_s`` and ``min_ttc_s`` to the leader (NaN if there never was one, or
    the ego never closed on it) and ``held_up_veh_s`` (see the module docstring).
    ``half_lengths``: half the ego's length plus half a car's [m]."""
    out = {"min_headway_s": math.nan, "min_ttc_s": math.nan, "held_up_veh_s": 0.0}
    if cars.empty or ego.empty:
        return out
    me = ego.set_index("t")[["ring_s", "lane", "speed_kmh"]]
    me = me.rename(columns={"ring_s": "ego_s", "lane": "ego_lane"})
    c = cars.join(me, on="t")
    c = c[c["lane"] == c["ego_lane"]]
    half = ring_length / 2
    delta = (c["ring_s"] - c["ego_s"] + half) % ring_length - half  # + ahead of the ego
    c = c.assign(gap=delta - half_lengths, ego_speed=c["speed_kmh"] / KMH_PER_MS)
    ahead = c[delta > 0]
    if not ahead.empty:
        leaders = ahead.loc[ahead.groupby("t")["gap"].idxmin()]
        gap, v = leaders["gap"].clip(lower=0.0), leaders["ego_speed"]
        moving = v > 0.1
        if moving.any():
            out["min_headway_s"] = float((gap[moving] / v[moving]).min())
        closing = v - leaders["speed"]
        fast = closing >= CLOSING_MIN_MS
        if fast.any():
            out["min_ttc_s"] = float((gap[fast] / closing[fast]).min())
    behind = c[delta < 0]
    held = behind["speed"] < behind["desired"] - HELD_UP_MARGIN_MS
    out["held_up_veh_s"] = round(float(held.sum()) * dt, 6)
    return out


def episode_metrics(
    ego: pd.DataFrame,
    cars: pd.DataFrame,
    dt: float,
    ring_length: float,
    half_lengths: float = CAR_LENGTH_M,
    circuit: bool = False,
) -> dict[str, float]:
    """The metrics of :data:`METRIC_COLUMNS` for one episode (``half_lengths``: half
    the ego's length plus half a car's [m]); the lap columns only on a ``circuit``
    (NaN, and ``laps`` 0, on the highway)."""
    laps = lap_times(ego, dt, ring_length) if circuit else []
    n = len(ego)
    sim_time = n * dt
    hit = ego["collision"].to_numpy(dtype=bool)
    collisions = int(np.sum(hit[1:] & ~hit[:-1]) + hit[:1].sum())  # contiguous runs
    lanes = ego["lane"].to_numpy()
    starts = lane_change_starts(ego)
    gaps = [ego["leader_gap_m"].iloc[i] for i in starts]
    gaps = [g for g in gaps if math.isfinite(g)]
    accel = ego["accel"].to_numpy()
    jerk = np.abs(np.diff(accel)) / dt if n > 1 else np.zeros(0)
    return {
        "sim_time_s": round(sim_time, 6),
        "return": float(ego["reward"].sum()),
        "collisions": collisions,
        "collisions_per_1000s": 1000.0 * collisions / sim_time if sim_time > 0 else 0.0,
        "offroad": int(ego["offroad"].any()),
        "mean_speed_kmh": float(ego["speed_kmh"].mean()) if n else 0.0,
        "traveling_lane_share": float(np.mean(lanes == 0)) if n else 0.0,
        "lane_changes": int(np.sum(lanes[1:] != lanes[:-1])),
        "overtakes": count_overtakes(ego, cars, ring_length),
        "lane_change_gap_m": float(np.mean(gaps)) if gaps else float("nan"),
        "mean_abs_jerk": float(jerk.mean()) if jerk.size else 0.0,
        **safety_margins(ego, cars, ring_length, half_lengths, dt),
        "laps": len(laps),
        "best_lap_s": min(laps) if laps else float("nan"),
        "mean_lap_s": float(np.mean(laps)) if laps else float("nan"),
    }


START_LINE_M = 20.0
"""An episode that starts within this distance past the start line times its first lap
from its start [m]; otherwise the first lap starts at the first crossing."""


def lap_times(ego: pd.DataFrame, dt: float, ring_length: float) -> list[float]:
    """The times of the complete laps of an episode [s]: from one crossing of the start
    line (``ring_s`` wrapping to 0; interpolated within the step) to the next."""
    s = ego["ring_s"].to_numpy(dtype=float)
    t = ego["t"].to_numpy(dtype=float)
    if len(s) < 2:
        return []
    crossings = [t[0] - dt] if s[0] < START_LINE_M else []  # the row after step 1
    for i in np.flatnonzero(s[1:] < s[:-1] - ring_length / 2) + 1:
        before = ring_length - s[i - 1]
        crossings.append(t[i - 1] + dt * before / (before + s[i]))
    return np.diff(crossings).tolist()
