"""The curvature preview: the road's bends ahead, an optional tail of the observation.

The edge rays see a corner only once its edge is in sight: in a 200 m sweeper on a 12 m
track the straight-ahead ray meets the outer edge ~50 m ahead, less than the car needs to
brake from 145 km/h for the 50 m arc behind it (docs/circuits.md, "Where they leave").
A driver who knows the course, or reads its map, sees further. The preview gives the
policy the centreline's mean curvature over windows ahead of the car's ring position
``s``: window ``i`` spans ``[s + e_i, s + e_(i+1)]`` for the edges ``e`` of the agent
file's ``curvature_preview_m``, its mean curvature is the road heading's change over the
window divided by its length (exact on the polygonal arcs, whatever the window), and the
value observed is

    sign(κ) · sqrt(|κ| · PREVIEW_RADIUS_REF_M)

(+ turning to the left, mirrored in right-hand traffic as every lateral item): 1 for a
15 m hairpin, 0.55 for a 50 m arc, 0.17 for a 500 m sweeper, 0 on a straight. The
square root is the curve's speed limit's shape (v ≤ sqrt(μ g / κ)): equal steps in the
value are equal steps in the speed a curve allows.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from sumo_rl_drive.env.observation import lateral_sign
from sumo_rl_drive.sim.road import RoadGeometry

PREVIEW_RADIUS_REF_M = 15.0  # the radius observed as 1 [m]
MAX_PREVIEW_WINDOWS = 32
MAX_PREVIEW_M = 1000.0  # the farthest edge [m]
TABLE_SPACING_M = 1.0  # the road heading's table (linear between its points) [m]


def preview_edges(edges_m: Sequence[float] | None) -> np.ndarray | None:
    """The window edges [m] of a preview (None: no preview); ValueError unless 2 to
    ``MAX_PREVIEW_WINDOWS`` + 1 edges ascend strictly within [0, ``MAX_PREVIEW_M``]."""
    if edges_m is None:
        return None
    v = [float(e) for e in edges_m]
    if not 2 <= len(v) <= MAX_PREVIEW_WINDOWS + 1:
        raise ValueError(f"must list 2 to {MAX_PREVIEW_WINDOWS + 1} edges (got {len(v)})")
    if any(not 0.0 <= e <= MAX_PREVIEW_M for e in v) or any(
        a >= b for a, b in zip(v[:-1], v[1:], strict=False)
    ):
        raise ValueError(f"must ascend strictly within [0, {MAX_PREVIEW_M:g}] m (got {v})")
    return np.asarray(v)


def preview_size(edges_m: Sequence[float] | None) -> int:
    """How many values the preview adds to the observation (its windows)."""
    return 0 if edges_m is None else len(edges_m) - 1


class CurvaturePreview:
    """The preview of one road for one set of window edges (module docstring)."""

    def __init__(self, geometry: RoadGeometry, edges_m: np.ndarray) -> None:
        self.length = geometry.length
        self.edges = np.asarray(edges_m, dtype=float)
        self._widths = np.diff(self.edges)
        self.side = lateral_sign(geometry)
        self._s, self._heading = _heading_table(geometry)
        self._turn = float(self._heading[-1] - self._heading[0])  # a lap's turn, ±2π [rad]

    def values(self, s: float) -> list[float]:
        """The observed values of the windows ahead of ring position ``s`` [m]."""
        laps, at = np.divmod(s + self.edges, self.length)
        heading = np.interp(at, self._s, self._heading) + laps * self._turn
        k = np.diff(heading) / self._widths  # mean curvature [1/m]
        return (self.side * np.sign(k) * np.sqrt(np.abs(k) * PREVIEW_RADIUS_REF_M)).tolist()


@functools.lru_cache(maxsize=64)
def _heading_table(geometry: RoadGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(s, heading)`` every ~``TABLE_SPACING_M`` from 0 to the length inclusive, the
    heading unwrapped [m, rad] (the last point is the first plus the lap's turn)."""
    n = max(int(math.ceil(geometry.length / TABLE_SPACING_M)), 3)
    s = np.arange(n + 1) * (geometry.length / n)
    return s, geometry.headings(s)
