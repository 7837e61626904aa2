"""A racing line: the closed path within the track's width that bends least.

Offsets ``d(s)`` from the centreline, within ``±max_offset``, that minimise the sum of
the squared second differences of the line's points (``C + d·N``, centreline points
``C`` and left normals ``N`` every :data:`SPACING_M`): a box-constrained least-squares
problem, solved by ADMM. Weighted by the points' spacing the sum is the integral of
curvature² (the minimum-curvature line); re-weighted by the line's own smoothed
curvature it leans toward the tightest corners, which set the lap time. The line goes in
wide, cuts to the inside at the apex and runs nearly straight through S-curves, so most
corners have larger radii than the centreline's; a hairpin's apex can bend tighter
(the line turns for longer instead). ``evaluate --policy racing-line``
(docs/circuits.md): 5-8.5 % faster laps than the centreline on the same grip.
"""

from __future__ import annotations

import math
import warnings
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from sumo_rl_drive.sim.road import RoadGeometry

SPACING_M = 4.0  # between the line's points [m]
REWEIGHTS = 8  # solves, each weighted by the line before it
# ADMM's penalty, a share of the normal matrix's mean diagonal: the fewest iterations
# measured (course-03, shares 1e-3 ... 1) from the centreline, and from the last line
COLD_RHO, WARM_RHO = 1e-3, 1.0
COARSEST = 200  # points: the first solve's grid
SMOOTH = 3  # the curvature weights' half window [points]
KAPPA_FLOOR = 0.005  # [1/m]: straights and sweepers keep a weight of about 1
ADMM_ITERATIONS = 20000


class RacingLine(NamedTuple):
    """The line on a grid of the centreline's ring coordinate ``s`` [m]."""

    s: np.ndarray  # centreline ring coordinates, evenly spaced from 0 [m]
    offset: np.ndarray  # the line's lateral offset d there, + left [m]
    curvature: np.ndarray  # the line's signed curvature there, + turning left [1/m]
    step: np.ndarray  # the line's own length from each point to the next [m]


@lru_cache(maxsize=16)
def racing_line(g: RoadGeometry, max_offset: float) -> RacingLine:
    """The least-bent line of the closed road ``g`` within ``|d| <= max_offset`` (module
    docstring), once per process and road (2-7 s a course; its arrays are shared: read
    them only)."""
    n = max(int(math.ceil(g.length / SPACING_M)), 8)
    s, centre, normal = _centreline(g, n)
    m, b = _second_differences(centre, normal)
    offset = _least_bent(g, n // 2, max_offset, s)  # the first solve's start
    window = np.ones(2 * SMOOTH + 1) / (2 * SMOOTH + 1)
    for r in range(REWEIGHTS):
        line, step = _path(centre, normal, offset)
        local = (step + np.roll(step, 1)) / 2  # the spacing at each point [m]
        # |D2 P| is about curvature * spacing²: weighted so the sum is the integral of
        # curvature² along the line, not smaller where the inside of a corner packs points;
        # then also by the line's own (smoothed) curvature, so that the sum is that of
        # curvature⁴: the tightest corner weighs most, as it does for the lap time
        kappa = np.convolve(np.abs(np.tile(_curvature(line), 3)), window, "same")[n : 2 * n]
        bend = (kappa + KAPPA_FLOOR) / KAPPA_FLOOR if r > 0 else np.ones(n)
        w = np.tile(local**-1.5 * bend, 2)[:, None]
        solved = _box_least_squares(w * m, w[:, 0] * b, max_offset, offset, WARM_RHO)
        offset = solved if r == 0 else (offset + solved) / 2
    line, step = _path(centre, normal, offset)
    result = RacingLine(s, offset, _curvature(line), step)
    for array in result:  # shared by every caller (lru_cache): read-only
        array.flags.writeable = False
    return result


def _path(
    centre: np.ndarray, normal: np.ndarray, offset: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The line's points and the length from each to the next [m]."""
    line = centre + offset[:, None] * normal
    return line, np.hypot(*(np.roll(line, -1, axis=0) - line).T)


def _centreline(g: RoadGeometry, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` ring coordinates evenly round ``g``, the centreline's points and left normals."""
    s = np.arange(n) * (g.length / n)
    pts = np.array([g.point_at(float(v)) for v in s])
    heading = np.unwrap(pts[:, 2])
    return s, pts[:, :2], np.stack([-np.sin(heading), np.cos(heading)], axis=1)


def _least_bent(g: RoadGeometry, n: int, bound: float, at: np.ndarray) -> np.ndarray:
    """The unweighted least-bent offsets on ``n`` points, at the ring coordinates ``at``:
    solved on half as many points first (a cold ADMM start from the centreline takes
    thousands of iterations, and a coarse grid's iterations are fewer and cheaper)."""
    s, centre, normal = _centreline(g, n)
    m, b = _second_differences(centre, normal)
    if n <= COARSEST:
        start, rho = np.zeros(n), COLD_RHO
    else:
        start, rho = _least_bent(g, n // 2, bound, s), WARM_RHO
    offset = _box_least_squares(m, b, bound, start, rho)
    return np.interp(at, s, offset, period=g.length)


def _second_differences(centre: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(m, b)`` with ``D2 (centre + d normal) = m @ d + b`` (``D2``: the closed second
    difference, x rows then y rows)."""
    n = len(centre)
    idx = np.arange(n)
    m = np.zeros((2 * n, n))
    for axis in (0, 1):
        rows = idx + axis * n
        m[rows, (idx - 1) % n] = normal[(idx - 1) % n, axis]
        m[rows, idx] = -2.0 * normal[:, axis]
        m[rows, (idx + 1) % n] = normal[(idx + 1) % n, axis]
    bend = np.roll(centre, 1, axis=0) - 2 * centre + np.roll(centre, -1, axis=0)
    return m, bend.T.reshape(-1)


def _box_least_squares(
    m: np.ndarray, b: np.ndarray, bound: float, start: np.ndarray, rho_share: float
) -> np.ndarray:
    """``argmin |m d + b|²`` over ``|d_i| <= bound``, by ADMM (the splitting ``d = z``, ``z`` in
    the box; one matrix inverse, then a product per iteration) to within 1 mm."""
    n = m.shape[1]
    h = m.T @ m
    g = m.T @ b
    rho = rho_share * float(np.mean(np.diag(h)))
    # in float32: half the time of each product, and the offsets need only millimetres
    solve = np.linalg.inv(h + rho * np.eye(n)).astype(np.float32)
    g = g.astype(np.float32)
    z = np.clip(start, -bound, bound).astype(np.float32)
    u = np.zeros(n, np.float32)
    for _ in range(ADMM_ITERATIONS):
        d = solve @ (rho * (z - u) - g)
        z_old = z
        z = np.clip(d + u, -bound, bound)
        u += d - z
        if np.abs(d - z).max() < 1e-3 and np.abs(z - z_old).max() < 1e-4:
            break
    else:
        warnings.warn(
            f"racing line: ADMM stopped after {ADMM_ITERATIONS} iterations with the offsets "
            f"{np.abs(d - z).max():.3f} m from the track's band",
            RuntimeWarning,
            stacklevel=2,
        )
    return z.astype(float)


def _curvature(line: np.ndarray) -> np.ndarray:
    """Signed curvature of a closed polyline at each point: the circle through it and its
    neighbours [1/m]."""
    a, b, c = np.roll(line, 1, axis=0), line, np.roll(line, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    sides = np.hypot(*(b - a).T) * np.hypot(*(c - b).T) * np.hypot(*(c - a).T)
    return 2.0 * cross / np.maximum(sides, 1e-12)
