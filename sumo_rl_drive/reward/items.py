"""Evaluation items ``f_k(s, a, s')``: what one env step knows, reduced to one float each.

Each item is a plain function of :class:`StepData` registered in :data:`ITEMS` with a
one-line description and its unit. Items never return NaN for finite input; "no car"
cases give ``inf`` (gaps, headways, TTC) or 0 (risk), which the evaluation functions
map sanely (e.g. ``lower_threshold(inf) == 1``).

``risk`` corrects a typo in the paper: it prints ``exp(x²/400 + y²/3)``; the minus sign
is missing (risk must fall with distance; one car 30 m ahead in the lane gives
``exp(-2.25) ≈ 0.105``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from operator import attrgetter
from typing import Any

import numpy as np

from sumo_rl_drive.units import KMH_PER_MS

SPEED_EPS_MS = 1e-3
"""[m/s] below this ego speed the time headway is taken as infinite."""

LANE_HALF_WIDTH_M = 1.75
"""[m] half a lane: other cars with |y| below this are in the ego's lane band (for TTC)."""

CUT_IN_BAND_M = 2.6
"""[m] cars behind with |y| below this count for ``rear_ttc_s``: from a lane centre (3.5 m
off) the ego is ~0.9 m into a lane change, still able to go back, when a car behind in
the lane it moves to enters the band."""


@dataclass(frozen=True)
class StepData:
    """What one env step knows, for computing evaluation items."""

    speed_kmh: float  # ego v_x in the local frame [km/h]
    lateral_speed: float  # ego v_y in the local frame [m/s]
    # p: -1 traveling-lane-side road edge, +1 passing-lane-side edge, lane centres ±0.5
    lane_offset: float
    heading_error: float  # ego heading minus road direction [rad]
    accel_x: float  # actor output, scaled [m/s²]
    accel_y: float  # actor output, scaled, plus v²·κ in the env's road action frame [m/s²]
    prev_accel_x: float  # previous step's accel_x [m/s²] (0 at episode start)
    prev_accel_y: float  # [m/s²]
    dt: float  # step length [s]
    # the observed cars (x forward, y left) in the ego frame [m], n ≤ 10: an (n, 2) array,
    # or a sequence of (x, y) pairs of floats (as the env gives them: no array to build)
    others_xy: np.ndarray | Sequence[tuple[float, float]]
    others_rel_speed: np.ndarray | Sequence[float]  # (n,) their speed minus the ego's [m/s]
    # bumper-to-bumper gap to the nearest car ahead in the ego's lane [m], inf if none
    leader_gap_m: float
    # distance from the ego's footprint to the nearer road edge [m], < 0 once over it
    edge_margin_m: float = math.inf


_STEP_FIELDS = tuple(f.name for f in fields(StepData))


def step_data(*values: float | np.ndarray | Sequence[Any]) -> StepData:
    """``StepData(*values)``, every field given, without the frozen ``__init__``'s
    ``object.__setattr__`` per field (the env builds one every step: half the cost)."""
    data = object.__new__(StepData)
    data.__dict__.update(zip(_STEP_FIELDS, values, strict=True))
    return data


@dataclass(frozen=True)
class Item:
    """One evaluation item: ``compute(data)`` gives its value in ``unit``."""

    name: str
    description: str
    unit: str
    compute: Callable[[StepData], float]


def _jerk(accel: float, prev: float, dt: float) -> float:
    if not dt > 0.0:
        raise ValueError(f"StepData.dt must be > 0 [s] to compute jerk, got {dt}")
    return (accel - prev) / dt


def _xy_rows(xy: np.ndarray | Sequence[tuple[float, float]]) -> Sequence[Sequence[float]]:
    """``others_xy`` as ``(x, y)`` rows of plain floats (fast one by one)."""
    if not isinstance(xy, np.ndarray):
        return xy
    pairs = xy.ndim == 2 and xy.shape[1] == 2
    rows: list[list[float]] = (xy if pairs else xy.reshape(-1, 2)).tolist()
    return rows


def _others(data: StepData) -> zip[tuple[Sequence[float], float]]:
    """The observed cars as ``((x, y), Δv)`` pairs, plain floats (fast one by one)."""
    rel = data.others_rel_speed
    if isinstance(rel, np.ndarray):
        rel = (rel if rel.ndim == 1 else rel.reshape(-1)).tolist()
    return zip(_xy_rows(data.others_xy), rel, strict=True)


def risk(data: StepData) -> float:
    """``Σ_k exp(-(x_k²/400 + y_k²/3))`` over the observed cars [1]; 0 with none."""
    total = 0.0
    for x, y in _xy_rows(data.others_xy):
        total += math.exp(-(x * x / 400.0 + y * y / 3.0))
    return total


def time_headway_s(data: StepData) -> float:
    """Gap to the leader divided by the ego speed [s]; inf if no leader or ego ≈ standing."""
    speed_ms = data.speed_kmh / KMH_PER_MS
    if math.isinf(data.leader_gap_m) or speed_ms < SPEED_EPS_MS:
        return math.inf
    return float(data.leader_gap_m) / speed_ms


def min_ttc_s(data: StepData) -> float:
    """Smallest time-to-collision [s] with a closing car ahead in the lane band; inf if none.

    Uses the centre-to-centre distance ``x_k`` (the ego frame has no car lengths):
    ``TTC_k = x_k / -Δv_k`` for cars with ``x_k > 0``, ``|y_k| < 1.75`` m and ``Δv_k < 0``.
    """
    best = math.inf
    for (x, y), dv in _others(data):
        if x > 0.0 and abs(y) < LANE_HALF_WIDTH_M and dv < 0.0:
            best = min(best, x / -dv)
    return best


def rear_ttc_s(data: StepData) -> float:
    """Smallest time-to-collision [s] of a car closing from behind within the cut-in band;
    inf if none.

    ``TTC_k = -x_k / Δv_k`` (centre to centre, as :func:`min_ttc_s`) for cars with
    ``x_k < 0``, ``|y_k| < CUT_IN_BAND_M`` and ``Δv_k > 0``: it falls when the ego moves
    into a lane in front of a faster car, before the two overlap.
    """
    best = math.inf
    for (x, y), dv in _others(data):
        if x < 0.0 and abs(y) < CUT_IN_BAND_M and dv > 0.0:
            best = min(best, -x / dv)
    return best


REAR_TTC_GATE_S = 3.0
"""[s] cars behind that would reach the ego within this count for ``rear_closing_lateral_m``
(in normal following SUMO's drivers stay above ~9 s; they fall below it on cut-ins)."""


def rear_closing_lateral_m(data: StepData) -> float:
    """Smallest lateral distance ``|y_k|`` [m] to a car closing from behind with a
    time-to-collision below ``REAR_TTC_GATE_S``; inf if none.

    From a lane centre such a car in the next lane is ~3.5 m off; the value shrinks as
    the ego moves toward its lane, step by step with the lateral action, so that a
    reward on it tells how far the ego has cut in, not only that it has.
    """
    best = math.inf
    for (x, y), dv in _others(data):
        if x < 0.0 and dv > 0.0 and -x < REAR_TTC_GATE_S * dv:
            best = min(best, abs(y))
    return best


def _field(name: str) -> Callable[[StepData], float]:
    """The item that is a field of :class:`StepData` as it is (a C-level getter)."""
    getter: Callable[[StepData], float] = attrgetter(name)
    return getter


ITEMS: dict[str, Item] = {
    it.name: it
    for it in (
        Item("speed_kmh", "ego speed v_x along its heading", "km/h", _field("speed_kmh")),
        Item("lateral_speed", "ego speed v_y across its heading", "m/s", _field("lateral_speed")),
        Item(
            "lane_offset",
            "track position p: -1/+1 traveling-/passing-side road edge, lanes at ±0.5",
            "1",
            _field("lane_offset"),
        ),
        Item("heading_error", "ego heading minus road direction", "rad", _field("heading_error")),
        Item("accel_x", "actor's longitudinal acceleration output", "m/s²", _field("accel_x")),
        Item(
            "accel_y",
            "lateral acceleration asked of the controller (actor output, + v²κ in the road frame)",
            "m/s²",
            _field("accel_y"),
        ),
        Item(
            "jerk_x",
            "change of accel_x per second",
            "m/s³",
            lambda d: _jerk(d.accel_x, d.prev_accel_x, d.dt),
        ),
        Item(
            "jerk_y",
            "change of accel_y per second",
            "m/s³",
            lambda d: _jerk(d.accel_y, d.prev_accel_y, d.dt),
        ),
        Item("risk", "Σ_k exp(-(x_k²/400 + y_k²/3)) over observed cars", "1", risk),
        Item(
            "leader_gap_m",
            "bumper-to-bumper gap to the car ahead in lane (inf if none)",
            "m",
            _field("leader_gap_m"),
        ),
        Item(
            "edge_margin_m",
            "ego footprint to the nearer road edge (< 0 once over it)",
            "m",
            _field("edge_margin_m"),
        ),
        Item(
            "time_headway_s",
            "leader gap / ego speed (inf if no leader or standing)",
            "s",
            time_headway_s,
        ),
        Item(
            "min_ttc_s",
            "min time-to-collision with closing cars ahead, |y| < 1.75 m (inf if none)",
            "s",
            min_ttc_s,
        ),
        Item(
            "rear_ttc_s",
            "min time-to-collision with closing cars behind, |y| < 2.6 m (inf if none)",
            "s",
            rear_ttc_s,
        ),
        Item(
            "rear_closing_lateral_m",
            "min |y| of cars closing from behind with TTC < 3 s (inf if none)",
            "m",
            rear_closing_lateral_m,
        ),
    )
}
"""Every evaluation item by name."""
