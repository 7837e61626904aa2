"""Distances along rays from a point on the road to the road's edges, from a few segments.

The ring's two road edges are nested convex polygons (checked when the geometry is built);
for a point on the road, :class:`RayCaster` finds, per ray, the one or two edge segments
that can hold the nearest hit by stepping from the segment beside the point, and computes
the hit with the same formula as the full search of :meth:`RoadGeometry.ray_distances
<sumo_rl_drive.sim.road.RoadGeometry.ray_distances>`, which it falls back to where it
cannot decide (off the road, an ambiguous sign, a hit beyond the window): the same values.
"""

from __future__ import annotations

import numpy as np

RAY_HIT_MIN = np.array([0.0, 0.0, -1.0, np.nextafter(1e-12, 1.0)])[:, None, None]
"""A ray hits a segment where (t, u', -u', |u × e|) >= these: ahead (t >= 0), on the
segment (0 <= u' <= 1), not parallel (|u × e| > 1e-12)."""


RAY_TOL_M = 1e-6
"""[m] :class:`RayCaster` decides by a sign only where the point lies this far from a
side's line, or a vertex this far from a ray's line (rounding errors are ~1e-13 m);
nearer, it tries both segments at a vertex, or gives up."""


class RayCaster:
    """The nearest road-edge hit of rays from a point on the road, from a few segments.

    The two road edges of the ring are nested convex polygons (checked when built, else
    :meth:`cast` always gives up): the outer one P around the road, the inner one Q
    around the infield. A ray from a point strictly between them leaves P through
    exactly one edge and enters Q through at most one before that; no other segment
    holds a crossing nearer than both (a ray inside the road meets nothing else). Seen
    from the point, P's vertices turn monotonically, and so do those of the edges of Q
    that face the point, so each is found by stepping from the segment beside the point.
    At a vertex (within :data:`RAY_TOL_M` of the ray's line) both of its segments are
    tried. The hit of a segment is computed as :meth:`RoadGeometry.ray_distances`
    computes it for every pair, so the result keeps its bits; that assumes no other
    segment of the window to be within 1e-9 rad of parallel to a ray with the point on
    its line to 2e-7 m (where that pair's own value would be rounding noise).
    """

    def __init__(self, start: np.ndarray, vec: np.ndarray) -> None:
        """``start``, ``vec``: (2, N, 2) vertices and segment vectors of the left (+d)
        and the right road edge, segment k beside centreline segment k."""
        self.n = start.shape[1]
        self.pts: list[list[list[float]]] = [start[e].tolist() for e in (0, 1)]
        self.vec: list[list[list[float]]] = [vec[e].tolist() for e in (0, 1)]
        self.seg_len: list[list[float]] = np.hypot(vec[..., 0], vec[..., 1]).tolist()
        rung = start[0] - start[1]  # right to left edge at each vertex
        self.rung: list[list[float]] = rung.tolist()
        self.rung_len: list[float] = np.hypot(rung[:, 0], rung[:, 1]).tolist()
        x, y = start[..., 0], start[..., 1]
        area = 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)
        self.inner = 0 if abs(area[0]) < abs(area[1]) else 1
        self.outer = 1 - self.inner
        self.sigma = 1.0 if area[0] > 0 else -1.0  # +1: the ring runs counterclockwise
        self.ok = bool(
            area[0] * area[1] > 0
            and all(self._convex(start[e], vec[e]) for e in (0, 1))
            and self._nested(start[self.inner], start[self.outer], vec[self.outer])
            and self._cells_convex(start)
        )

    def _convex(self, pts: np.ndarray, vec: np.ndarray) -> bool:
        nxt = np.roll(vec, -1, axis=0)
        turn = vec[:, 0] * nxt[:, 1] - vec[:, 1] * nxt[:, 0]
        return bool(np.all(self.sigma * turn >= 0.0))

    def _nested(self, inner: np.ndarray, outer: np.ndarray, outer_vec: np.ndarray) -> bool:
        """Every vertex of Q strictly inside P (P convex): Q lies inside P."""
        rel = inner[:, None, :] - outer[None, :, :]  # (N inner, N outer, 2)
        side = outer_vec[None, :, 0] * rel[..., 1] - outer_vec[None, :, 1] * rel[..., 0]
        return bool(np.all(self.sigma * side > RAY_TOL_M * np.hypot(*outer_vec.T)[None, :]))

    def _cells_convex(self, start: np.ndarray) -> bool:
        """Each cell (right k, right k+1, left k+1, left k) a convex quadrilateral."""
        quad = np.stack([start[1], np.roll(start[1], -1, 0), np.roll(start[0], -1, 0), start[0]])
        side = np.roll(quad, -1, axis=0) - quad  # (4, N, 2)
        nxt = np.roll(side, -1, axis=0)
        turn = side[..., 0] * nxt[..., 1] - side[..., 1] * nxt[..., 0]
        return bool(np.all(turn > 0.0))

    def _cell(self, x: float, y: float, k: int) -> int | None:
        """The cell around segment k, k + 1 or k - 1 that holds (x, y) with a margin
        (never for a NaN point: each test is written to fail on NaN)."""
        n, left, right, vec = self.n, self.pts[0], self.pts[1], self.vec
        for c in (k, (k + 1) % n, (k - 1) % n):
            rx, ry = right[c]
            ex, ey = vec[1][c]
            if not ex * (y - ry) - ey * (x - rx) > RAY_TOL_M * self.seg_len[1][c]:
                continue  # not left of the right edge
            lx, ly = left[c]
            ex, ey = vec[0][c]
            if not ex * (y - ly) - ey * (x - lx) < -RAY_TOL_M * self.seg_len[0][c]:
                continue  # not right of the left edge
            ex, ey = self.rung[c]
            if not ex * (y - ry) - ey * (x - rx) < -RAY_TOL_M * self.rung_len[c]:
                continue  # not ahead of the cell's first rung
            c1 = (c + 1) % n
            rx, ry = right[c1]
            ex, ey = self.rung[c1]
            if not ex * (y - ry) - ey * (x - rx) > RAY_TOL_M * self.rung_len[c1]:
                continue  # not behind its last rung
            return c
        return None

    def cast(
        self,
        x: float,
        y: float,
        cos: list[float],
        sin: list[float],
        max_range: float,
        k: int,
        lo: int,
        hi: int,
    ) -> list[float] | None:
        """Each ray's nearest hit among the segments of the window ``lo:hi`` (indices
        over three laps), capped at ``max_range``; None where this search cannot tell
        (the point not on the road near segment ``k``, an ambiguous sign, the hit
        beyond the window)."""
        if not self.ok:
            return None
        cell = self._cell(x, y, k)
        if cell is None:
            return None
        n, sg, tol = self.n, self.sigma, RAY_TOL_M
        width = n if hi - lo >= n else hi - lo  # (i - lo) % n < width: i in the window
        if (cell - lo) % n >= width:
            return None  # (only for a window of a few metres)
        q_pts, q_vec, q_len = self.pts[self.inner], self.vec[self.inner], self.seg_len[self.inner]
        p_pts, p_vec = self.pts[self.outer], self.vec[self.outer]
        nxt = (cell + 1) % n
        # the cell's corners from the point: Q's and P's vertices at either end
        qx, qy = q_pts[cell]
        q0x, q0y = qx - x, qy - y
        qx, qy = q_pts[nxt]
        q1x, q1y = qx - x, qy - y
        px, py = p_pts[cell]
        p0x, p0y = px - x, py - y
        px, py = p_pts[nxt]
        p1x, p1y = px - x, py - y
        qex, qey = q_vec[cell]
        pex, pey = p_vec[cell]
        ntol, nsg = -tol, -sg
        out: list[float] = []
        for ux, uy in zip(cos, sin, strict=True):
            pts, vec = q_pts, q_vec
            i = -1  # the segment found (of Q, else of P)
            if sg * (qex * uy - qey * ux) > 0.0:  # towards Q's side of its edge's line
                # Q's edges facing the point, stepping until the ray lies between the
                # directions to an edge's ends (they turn against the ring's sense)
                c1 = nsg * (q0x * uy - q0y * ux)
                c2 = nsg * (ux * q1y - uy * q1x)
                i = j = cell
                if c1 < ntol or c2 < ntol:
                    if c1 < ntol and c2 < ntol:
                        return None
                    step = -1 if c1 < ntol else 1
                    ax, ay, bx, by = q0x, q0y, q1x, q1y
                    for _ in range(n):  # facing edges: fewer than n
                        j = (j + step) % n
                        if step < 0:
                            bx, by = ax, ay
                            qx, qy = q_pts[j]
                            ax, ay = qx - x, qy - y
                        else:
                            ax, ay = bx, by
                            qx, qy = q_pts[(j + 1) % n]
                            bx, by = qx - x, qy - y
                        ex, ey = q_vec[j]
                        facing = sg * (ey * ax - ex * ay)  # < 0: the point outside edge j
                        if facing > ntol * q_len[j]:
                            if facing < tol * q_len[j]:
                                return None  # the point (nearly) on the line of edge j
                            i = -1  # past the edges facing the point: the ray misses Q
                            break
                        c1 = nsg * (ax * uy - ay * ux)
                        c2 = nsg * (ux * by - uy * bx)
                        if (c1 if step < 0 else c2) >= ntol:
                            i = j
                            break
                    else:
                        return None
                    if i >= 0 and (i - lo) % n >= width:
                        return None  # Q entered beyond the window
            if i < 0:
                # P's edges, stepping until the ray lies between the directions to an
                # edge's ends (in the ring's sense)
                pts, vec = p_pts, p_vec
                c1 = sg * (p0x * uy - p0y * ux)
                c2 = sg * (ux * p1y - uy * p1x)
                i = cell
                if c1 < ntol or c2 < ntol:
                    if c1 < ntol and c2 < ntol:  # either way round: along the ray
                        step = 1 if ux * pex + uy * pey >= 0.0 else -1
                    else:
                        step = -1 if c1 < ntol else 1
                    ax, ay, bx, by = p0x, p0y, p1x, p1y
                    for _ in range(n):  # one lap at most
                        i = (i + step) % n
                        if (i - lo) % n >= width:
                            return None  # P left beyond the window
                        if step < 0:
                            bx, by = ax, ay
                            px, py = p_pts[i]
                            ax, ay = px - x, py - y
                        else:
                            ax, ay = bx, by
                            px, py = p_pts[(i + 1) % n]
                            bx, by = px - x, py - y
                        c1 = sg * (ax * uy - ay * ux)
                        c2 = sg * (ux * by - uy * bx)
                        if (c1 if step < 0 else c2) >= ntol:
                            break
                    else:
                        return None
            # The hit of segment i (in the window), as ray_distances computes each pair
            # (o: the segment's start from the point); where the ray passes (nearly)
            # through a vertex of segment i, also that of the neighbour beyond it.
            best = max_range
            hit = False
            px, py = pts[i]
            ex, ey = vec[i]
            ox, oy = px - x, py - y
            denom = ux * ey - uy * ex
            if not -1e-12 <= denom <= 1e-12:  # not parallel
                t = (ox * ey - oy * ex) / denom
                along = (ox * uy - oy * ux) / denom
                if t >= 0 and 0 <= along <= 1:  # not (t < 0 or along < 0 or along > 1)
                    hit = True
                    best = t if t < best else best
            if c1 <= tol or c2 <= tol:
                near_vertex = (((i - 1) % n,) if c1 <= tol else ()) + (
                    ((i + 1) % n,) if c2 <= tol else ()
                )
                for j in near_vertex:
                    if (j - lo) % n >= width:
                        continue
                    px, py = pts[j]
                    ex, ey = vec[j]
                    ox, oy = px - x, py - y
                    denom = ux * ey - uy * ex
                    if -1e-12 <= denom <= 1e-12:
                        continue  # parallel
                    t = (ox * ey - oy * ex) / denom
                    along = (ox * uy - oy * ux) / denom
                    if t < 0 or along < 0 or along > 1:
                        continue
                    hit = True
                    if t < best:
                        best = t
            if not hit:
                return None  # the segment found does not hold the hit: inconsistent
            out.append(best)
        return out
