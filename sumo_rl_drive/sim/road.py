"""Road geometry of the ring, computed from the built network's lane shapes.

The ring is held as one closed polyline, the road centreline (the line between lane 0
and lane 1), obtained by averaging the two lanes' shapes point by point through every
edge and junction (internal) lane in driving order. Everything the bridge and the
observation need (ring coordinate ``s``, signed lateral offset ``d``, road heading,
distances to the road edges along rays) is computed on that polyline, so it is correct
across edge joints and the ring's wrap-around.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.sim.network import RING_EDGES, is_lefthand, read_net_header

LOCAL_SEARCH_MAX_D_M = 20.0
"""A projection found near a hint counts only this close to the centreline [m]: other
parts of the ring lie more than twice as far (curve radius > 20 m), so it is the nearest."""


@dataclass(frozen=True)
class EdgeSpan:
    """Where a normal (non-internal) edge lies on the ring."""

    edge_id: str
    s_start: float  # centreline coordinate of the edge's start [m]
    s_end: float  # [m]
    lane_length: float  # SUMO's length of the edge's lanes (positions run 0..this) [m]


@dataclass(frozen=True)
class Projection:
    """A point expressed in ring coordinates."""

    s: float  # centreline coordinate [0, length) [m]
    d: float  # signed lateral offset from the centreline, + to the left of travel [m]
    road_heading: float  # direction of travel at s, counterclockwise from +x [rad]


class RoadGeometry:
    """Closed centreline polyline with the queries the env needs."""

    def __init__(
        self,
        centre: np.ndarray,
        lane_width: float,
        lefthand: bool,
        spans: list[EdgeSpan],
        lane_shapes: list[np.ndarray],
    ) -> None:
        self.centre = np.asarray(centre, dtype=float)  # (N, 2), not closed [m]
        nxt = np.roll(self.centre, -1, axis=0)
        self.seg_vec = nxt - self.centre  # (N, 2)
        self.seg_len = np.hypot(self.seg_vec[:, 0], self.seg_vec[:, 1])
        keep = self.seg_len > 1e-6
        self.centre, self.seg_vec, self.seg_len = (
            self.centre[keep],
            self.seg_vec[keep],
            self.seg_len[keep],
        )
        self.seg_dir = self.seg_vec / self.seg_len[:, None]
        self.seg_heading = np.arctan2(self.seg_dir[:, 1], self.seg_dir[:, 0])
        # Half the turn at each segment's start and end vertex: the road heading runs
        # linearly from one vertex tangent to the next (exact on a polygonal circle), so
        # it does not jump by whole chord angles at the vertices.
        turn = np.angle(np.exp(1j * (self.seg_heading - np.roll(self.seg_heading, 1))))
        self._half_turn_in: list[float] = (turn / 2).tolist()
        self._half_turn_out: list[float] = (np.roll(turn, -1) / 2).tolist()
        self.cum_s = np.concatenate([[0.0], np.cumsum(self.seg_len)[:-1]])
        self.length = float(self.seg_len.sum())  # centreline length [m]
        self.lane_width = lane_width
        self.half_width = lane_width  # two lanes: road edge at |d| = one lane width [m]
        self.lefthand = lefthand
        # Lane 1 (passing) lies left of travel in right-hand traffic, right in left-hand.
        self.passing_sign = -1.0 if lefthand else 1.0
        self.spans = spans
        self.lane_shapes = lane_shapes
        self.edges = [self._offset(+self.half_width), self._offset(-self.half_width)]
        n = len(self.centre)
        self._n = n
        # plain-float copies for the scalar paths (numpy scalars are slow one by one)
        self._centre_list = self.centre.tolist()
        self._seg_dir_list = self.seg_dir.tolist()
        self._seg_vec_list = self.seg_vec.tolist()
        self._seg_len_list = self.seg_len.tolist()
        self._cum_s_list = self.cum_s.tolist()
        self._heading_list = self.seg_heading.tolist()
        self._cum_ext = np.concatenate(
            [self.cum_s - self.length, self.cum_s, self.cum_s + self.length]
        )
        # Edge segment k of both road edges (start, vector) beside centreline segment k,
        # repeated over three laps like _cum_ext, so a ray window is one contiguous slice.
        start = np.stack(self.edges)  # (2, N, 2)
        vec = np.roll(start, -1, axis=1) - start
        self._edge_px, self._edge_py = (np.tile(start[..., j], (1, 3)) for j in (0, 1))
        self._edge_ex, self._edge_ey = (np.tile(vec[..., j], (1, 3)) for j in (0, 1))

    # ------------------------------------------------------------------ building
    @classmethod
    def from_net_file(cls, path: Path) -> RoadGeometry:
        """Read a ring built by :mod:`sumo_rl_drive.sim.network` (two lanes per edge)."""
        import sumolib  # the pinned SUMO tools; pure Python, no simulation

        if not Path(path).is_file():
            raise ConfigError(f"network file not found: {path}")
        try:
            net = sumolib.net.readNet(str(path), withInternal=True)
        except Exception as e:  # noqa: BLE001 - sumolib raises SAX, Value and Key errors
            first = str(e).splitlines()[0] if str(e) else ""
            why = f"{type(e).__name__}: {first}"
            raise ConfigError(f"{path}: not a readable SUMO network ({why})") from None
        lefthand = bool(getattr(net, "_lefthand", False)) or is_lefthand(read_net_header(path))
        pieces: list[tuple[str, bool]] = []  # (edge or internal edge id, is_internal)
        for k, eid in enumerate(RING_EDGES):
            if not net.hasEdge(eid):
                raise ConfigError(f"{path}: not a ring network (edge {eid!r} missing)")
            pieces.append((eid, False))
            edge = net.getEdge(eid)
            nxt = RING_EDGES[(k + 1) % len(RING_EDGES)]
            if not any(e.getID() == nxt for e in edge.getOutgoing()):
                # SUMO itself crashes on the looping routes of such a net
                raise ConfigError(f"{path}: not a closed ring (no connection {eid!r} -> {nxt!r})")
            conns = [c for out in edge.getOutgoing().values() for c in out]
            via = {c.getViaLaneID().rsplit("_", 1)[0] for c in conns if c.getViaLaneID()}
            pieces += [(v, True) for v in sorted(via)]
        lane_pts: list[list[np.ndarray]] = [[], []]
        spans: list[EdgeSpan] = []
        s = 0.0
        for pid, internal in pieces:
            edge = net.getEdge(pid)
            lanes = edge.getLanes()
            if len(lanes) != 2:
                raise ConfigError(f"{path}: edge {pid!r} has {len(lanes)} lanes, expected 2")
            shapes = [np.asarray(lane.getShape(), dtype=float) for lane in lanes]
            if shapes[0].shape != shapes[1].shape:
                raise ConfigError(f"{path}: lane shapes of edge {pid!r} are not parallel")
            mid = (shapes[0] + shapes[1]) / 2
            piece_len = float(np.hypot(*np.diff(mid, axis=0).T).sum())
            if not internal:
                spans.append(EdgeSpan(pid, s, s + piece_len, lanes[0].getLength()))
            s += piece_len
            for k in range(2):
                lane_pts[k].append(shapes[k])
        lane_shapes = [np.concatenate(p) for p in lane_pts]
        centre = (lane_shapes[0] + lane_shapes[1]) / 2
        width = float(net.getEdge(RING_EDGES[0]).getLanes()[0].getWidth())
        return cls(centre, width, lefthand, spans, lane_shapes)

    def _offset(self, d: float) -> np.ndarray:
        """The centreline offset by ``d`` to the left of travel (vertex normals)."""
        prev_dir = np.roll(self.seg_dir, 1, axis=0)
        tangent = prev_dir + self.seg_dir
        tangent /= np.hypot(tangent[:, 0], tangent[:, 1])[:, None]
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        cos_half = np.einsum("ij,ij->i", tangent, self.seg_dir)  # miter correction
        return self.centre + normal * (d / cos_half)[:, None]

    # ------------------------------------------------------------------ queries
    def project(self, x: float, y: float, near_s: float | None = None) -> Projection:
        """Ring coordinates of the world point (x, y) [m].

        ``near_s``, a ring coordinate the point is known to be close to (e.g. the car's at
        the last step), lets a search of the few segments around it stand in for the
        search of all of them; the answer is the same: the full search runs whenever the
        nearest segment found lies at the edge of that neighbourhood or the point is more
        than :data:`LOCAL_SEARCH_MAX_D_M` from it.
        """
        if near_s is not None:
            local = self._project_near(x, y, near_s)
            if local is not None:
                return local
        rx = x - self.centre[:, 0]
        ry = y - self.centre[:, 1]
        t = np.clip((rx * self.seg_dir[:, 0] + ry * self.seg_dir[:, 1]) / self.seg_len, 0.0, 1.0)
        px = rx - t * self.seg_vec[:, 0]
        py = ry - t * self.seg_vec[:, 1]
        i = int(np.argmin(px * px + py * py))
        return self._projection(i, float(rx[i]), float(ry[i]), float(t[i]))

    def _project_near(self, x: float, y: float, near_s: float) -> Projection | None:
        """:meth:`project` over the segments within two of ``near_s``'s; None if the
        nearest of them is an outer one (the true nearest may lie beyond) or more than
        :data:`LOCAL_SEARCH_MAX_D_M` away."""
        k = int(np.searchsorted(self.cum_s, near_s % self.length, side="right")) - 1
        n = self._n
        best: tuple[float, int, float, float, float] | None = None
        for i in sorted((k + j) % n for j in range(-2, 3)):  # ties go to the lower index
            ux, uy = self._seg_dir_list[i]
            rx, ry = x - self._centre_list[i][0], y - self._centre_list[i][1]
            seg_len = self._seg_len_list[i]
            t = (rx * ux + ry * uy) / seg_len
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            vx, vy = self._seg_vec_list[i]
            px, py = rx - t * vx, ry - t * vy
            dist2 = px * px + py * py
            if best is None or dist2 < best[0]:
                best = (dist2, i, rx, ry, t)
        assert best is not None
        dist2, i, rx, ry, t = best
        if (i - k) % n in (2, n - 2) or dist2 > LOCAL_SEARCH_MAX_D_M**2:
            return None  # an outer segment, or far off (a stale hint): look everywhere
        return self._projection(i, rx, ry, t)

    def _projection(self, i: int, rx: float, ry: float, t: float) -> Projection:
        """The projection onto segment ``i`` at fraction ``t`` of a point at (rx, ry) from
        the segment's start."""
        ux, uy = self._seg_dir_list[i]
        vx, vy = self._seg_vec_list[i]
        cross = ux * ry - uy * rx
        dist = math.hypot(rx - t * vx, ry - t * vy)
        s = (self._cum_s_list[i] + t * self._seg_len_list[i]) % self.length
        return Projection(s, math.copysign(dist, cross), self._heading(i, t))

    def point_at(self, s: float, d: float = 0.0) -> tuple[float, float, float]:
        """World (x, y, road heading) at ring coordinate ``s`` and lateral offset ``d``."""
        s %= self.length
        i = int(np.searchsorted(self.cum_s, s, side="right") - 1)
        along = s - self.cum_s[i]
        ux, uy = self.seg_dir[i]
        x = self.centre[i, 0] + ux * along - uy * d
        y = self.centre[i, 1] + uy * along + ux * d
        return float(x), float(y), self._heading(i, float(along / self.seg_len[i]))

    def _heading(self, i: int, t: float) -> float:
        """Road heading at fraction ``t`` along segment ``i`` [rad]."""
        return (
            self._heading_list[i] - self._half_turn_in[i] * (1.0 - t) + self._half_turn_out[i] * t
        )

    def curvature(self, s: float, half_window: float = 15.0) -> float:
        """Signed road curvature at ``s`` (+ turning left) [1/m].

        From the circle through the centreline points at ``s`` and ``s ± half_window``; a
        heading difference would jump by whole chord angles on the polygonal curves.
        """
        ax, ay, _ = self.point_at(s - half_window)
        bx, by, _ = self.point_at(s)
        cx, cy, _ = self.point_at(s + half_window)
        cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)  # twice the signed area
        sides = (
            math.hypot(bx - ax, by - ay)
            * math.hypot(cx - bx, cy - by)
            * math.hypot(cx - ax, cy - ay)
        )
        return 2.0 * cross / sides if sides > 0 else 0.0

    def curvature_table(
        self, spacing: float = 1.0, half_window: float = 5.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(s, curvature)`` [m, 1/m] every ``spacing`` around the ring, for lookups with
        ``np.interp(..., period=length)``: the change of the road heading (see
        :meth:`point_at`) over ``s ± half_window``, divided by the window. Exact on the
        polygonal circles; at a straight-curve joint it ramps over twice the window."""
        n = max(int(math.ceil(self.length / spacing)), 3)
        s = np.arange(n) * (self.length / n)

        def heading(at: np.ndarray) -> np.ndarray:
            return np.unwrap([self.point_at(float(v))[2] for v in at])

        turned = heading(s + half_window) - heading(s - half_window)
        turned = np.angle(np.exp(1j * turned))  # the window's own turn, never a full lap
        return s, turned / (2 * half_window)

    def lane_offset(self, d: float) -> float:
        """Side-normalised track position p: -1/+1 at the traveling/passing-side edge."""
        return self.passing_sign * d / self.half_width

    def lane_centre_d(self, lane_index: int) -> float:
        """Lateral offset ``d`` of a lane's centre (0 traveling, 1 passing) [m]."""
        p = -0.5 if lane_index == 0 else 0.5
        return p * self.half_width / self.passing_sign

    def ring_delta(self, s_from: float, s_to: float) -> float:
        """Signed along-ring distance from ``s_from`` to ``s_to``, wrapped to ±length/2 [m]."""
        return (s_to - s_from + self.length / 2) % self.length - self.length / 2

    def edge_position(self, s: float) -> tuple[str, float]:
        """SUMO (edge id, lane position) of ring coordinate ``s`` (junction gaps skip ahead)."""
        s %= self.length
        for span in self.spans:
            if span.s_start <= s < span.s_end:
                frac = (s - span.s_start) / (span.s_end - span.s_start)
                return span.edge_id, frac * span.lane_length
        nxt = min(self.spans, key=lambda sp: (sp.s_start - s) % self.length)
        return nxt.edge_id, 0.0

    def ray_distances(
        self,
        x: float,
        y: float,
        yaw: float,
        angles: np.ndarray,
        max_range: float,
        s: float | None = None,
    ) -> np.ndarray:
        """Distance to the nearest road edge along rays at ``yaw + angles`` [m], capped.

        With the point's ring coordinate ``s``, only the road edges from ``s - max_range/4``
        to ``s + max_range`` are searched (rays look forward; this is 3-5x faster).
        """
        if s is None:
            lo, hi = self._n, 2 * self._n  # the middle lap: every segment once
        else:
            lo = int(np.searchsorted(self._cum_ext, s - max_range / 4)) - 1
            hi = int(np.searchsorted(self._cum_ext, s + max_range)) + 1
        ex = self._edge_ex[:, lo:hi].ravel()  # segment vectors (M,)
        ey = self._edge_ey[:, lo:hi].ravel()
        ox = (self._edge_px[:, lo:hi] - x).ravel()  # segment starts from the point (M,)
        oy = (self._edge_py[:, lo:hi] - y).ravel()
        ang = yaw + angles
        ux, uy = np.cos(ang)[:, None], np.sin(ang)[:, None]  # (R, 1)
        # ray p + t·u meets segment o + u'·e where t = (o × e)/(u × e), u' = (o × u)/(u × e)
        denom = ux * ey - uy * ex  # (R, M)
        parallel = np.abs(denom) <= 1e-12
        denom[parallel] = 1.0
        t = (ox * ey - oy * ex) / denom
        along = (ox * uy - oy * ux) / denom
        miss = parallel | (t < 0) | (along < 0) | (along > 1)
        t[miss] = max_range
        return np.minimum(t.min(axis=1), max_range)


@lru_cache(maxsize=8)
def road_geometry(net_file: Path) -> RoadGeometry:
    """The geometry of a network file, parsed once per process."""
    return RoadGeometry.from_net_file(net_file)
