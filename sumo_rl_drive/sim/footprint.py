"""Vehicle footprints: oriented rectangles, their overlap and their lateral extent."""

from __future__ import annotations

import math


def corners(
    cx: float, cy: float, heading: float, length: float, width: float
) -> list[tuple[float, float]]:
    """The four corners of a footprint centred at (cx, cy) [m]."""
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    return [
        (cx + c * dx - s * dy, cy + s * dx + c * dy)
        for dx, dy in ((hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw))
    ]


def overlap(
    a: tuple[float, float, float, float, float], b: tuple[float, float, float, float, float]
) -> bool:
    """Whether two footprints ``(cx, cy, heading, length, width)`` overlap (separating axes)."""
    ca, cb = corners(*a), corners(*b)
    for heading in (a[2], a[2] + math.pi / 2, b[2], b[2] + math.pi / 2):
        ux, uy = math.cos(heading), math.sin(heading)
        pa = [x * ux + y * uy for x, y in ca]
        pb = [x * ux + y * uy for x, y in cb]
        if max(pa) < min(pb) or max(pb) < min(pa):
            return False
    return True


def lateral_extent(
    d: float, heading_error: float, length: float, width: float
) -> tuple[float, float]:
    """(min, max) lateral offset of a footprint whose centre is at offset ``d`` [m]."""
    half = abs(length / 2 * math.sin(heading_error)) + abs(width / 2 * math.cos(heading_error))
    return d - half, d + half
