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
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.sim.network import RING_EDGES, is_lefthand, read_net_header
from sumo_rl_drive.sim.rays import RAY_HIT_MIN, RayCaster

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


class Projection(NamedTuple):
    """A point expressed in ring coordinates (an immutable named tuple: cheap to build)."""

    s: float  # centreline coordinate [0, length) [m]
    d: float  # signed lateral offset from the centreline, + to the left of travel [m]
    road_heading: float  # direction of travel at s, counterclockwise from +x [rad]


_new_tuple = tuple.__new__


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
        # per segment: start, direction, vector and length, one tuple (_project_near)
        self._seg_rows: list[tuple[float, float, float, float, float, float, float]] = [
            (cx, cy, ux, uy, length, vx, vy)
            for (cx, cy), (ux, uy), (vx, vy), length in zip(
                self._centre_list,
                self._seg_dir_list,
                self._seg_vec_list,
                self._seg_len_list,
                strict=True,
            )
        ]
        # the five segments around segment k, in index order (ties go to the lower index)
        self._near_segments: list[tuple[int, ...]] = [
            tuple(sorted((k + j) % n for j in range(-2, 3))) for k in range(n)
        ]
        self._cum_ext = np.concatenate(
            [self.cum_s - self.length, self.cum_s, self.cum_s + self.length]
        )
        self._cum_ext_list: list[float] = self._cum_ext.tolist()
        # Edge segment k of both road edges beside centreline segment k, repeated over
        # three laps like _cum_ext: column 2k + e is segment k of edge e, so that a ray
        # window is one slice of columns; rows (vector y, vector x, start x, start y).
        start = np.stack(self.edges)  # (2, N, 2)
        vec = np.roll(start, -1, axis=1) - start
        rows = (vec[..., 1], vec[..., 0], start[..., 0], start[..., 1])  # each (2, N)
        self._ray_segments = np.stack([np.tile(r.T.reshape(-1), 3) for r in rows])  # (4, 6N)
        self._rays = RayCaster(start, vec)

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
        k = bisect_right(self._cum_s_list, near_s % self.length) - 1
        rows = self._seg_rows
        best_i = -1
        best_d2 = best_rx = best_ry = best_t = 0.0
        for i in self._near_segments[k]:  # in index order: ties go to the lower index
            cx, cy, ux, uy, seg_len, vx, vy = rows[i]
            rx, ry = x - cx, y - cy
            t = (rx * ux + ry * uy) / seg_len
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            px, py = rx - t * vx, ry - t * vy
            dist2 = px * px + py * py
            if best_i < 0 or dist2 < best_d2:
                best_i, best_d2, best_rx, best_ry, best_t = i, dist2, rx, ry, t
        n = self._n
        if (best_i - k) % n in (2, n - 2) or best_d2 > LOCAL_SEARCH_MAX_D_M**2:
            return None  # an outer segment, or far off (a stale hint): look everywhere
        return self._projection(best_i, best_rx, best_ry, best_t)

    def _projection(self, i: int, rx: float, ry: float, t: float) -> Projection:
        """The projection onto segment ``i`` at fraction ``t`` of a point at (rx, ry) from
        the segment's start."""
        _, _, ux, uy, seg_len, vx, vy = self._seg_rows[i]
        cross = ux * ry - uy * rx
        dist = math.hypot(rx - t * vx, ry - t * vy)
        s = (self._cum_s_list[i] + t * seg_len) % self.length
        heading = (
            self._heading_list[i] - self._half_turn_in[i] * (1.0 - t) + self._half_turn_out[i] * t
        )
        # Projection(...) without its __new__ call (this runs every step)
        return _new_tuple(Projection, (s, math.copysign(dist, cross), heading))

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

    def headings(self, s: np.ndarray) -> np.ndarray:
        """The road heading at each ring coordinate of ``s`` (see :meth:`point_at`),
        unwrapped along the array [rad]."""
        return np.unwrap([self.point_at(float(v))[2] for v in s])

    def curvature_table(
        self, spacing: float = 1.0, half_window: float = 5.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(s, curvature)`` [m, 1/m] every ``spacing`` around the ring, for lookups with
        ``np.interp(..., period=length)``: the change of the road heading (see
        :meth:`point_at`) over ``s ± half_window``, divided by the window. Exact on the
        polygonal circles; at a straight-curve joint it ramps over twice the window."""
        n = max(int(math.ceil(self.length / spacing)), 3)
        s = np.arange(n) * (self.length / n)
        turned = self.headings(s + half_window) - self.headings(s - half_window)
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

        The nearest crossing, over the edge segments searched, of the ray with a segment:
        ``t`` along the ray and ``u'`` along the segment from the formulas in the code,
        a hit where ``t >= 0`` and ``0 <= u' <= 1`` unless ``|u × e| <= 1e-12``
        (parallel); ``max_range`` if there is none nearer.

        With the point's ring coordinate ``s``, only the road edges from ``s - max_range/4``
        to ``s + max_range`` are searched (rays look forward; this is 3-5x faster), and
        for a point on the road a search along the edges finds, for each ray, the few
        segments that can hold that nearest hit (:class:`RayCaster`): the same values,
        to the bit, as trying every (ray, segment) pair, which it does otherwise.
        """
        return np.array(self.ray_distance_list(x, y, yaw, angles, max_range, s))

    def ray_distance_list(
        self,
        x: float,
        y: float,
        yaw: float,
        angles: np.ndarray | Sequence[float],
        max_range: float,
        s: float | None = None,
    ) -> list[float]:
        """:meth:`ray_distances` as a list of floats (``angles`` may be a sequence of floats)."""
        # cos and sin of yaw + angles with math, at half numpy's cost; for float64 angles
        # (the env's) the same bits as numpy's here (tests/sim/test_road_reference.py
        # compares with the numpy version); an array of float32 angles is taken as float64
        cos: list[float] = []
        sin: list[float] = []
        for a in angles.tolist() if isinstance(angles, np.ndarray) else angles:
            a += yaw
            cos.append(math.cos(a))
            sin.append(math.sin(a))
        if s is None:
            lo, hi = self._n, 2 * self._n  # the middle lap: every segment once
        else:
            lo = bisect_left(self._cum_ext_list, s - max_range / 4) - 1
            hi = bisect_left(self._cum_ext_list, s + max_range) + 1
            k = bisect_right(self._cum_s_list, s % self.length) - 1  # the segment at s
            found = self._rays.cast(x, y, cos, sin, max_range, k, lo, hi)
            if found is not None:
                return found
        # rows e_y, e_x, o_x, o_y, shape (4, M): the segment vectors e and the segment
        # starts o from the point (subtracting 0 leaves e as it is)
        w = self._ray_segments[:, 2 * lo : 2 * hi] - np.array((0.0, 0.0, x, y))[:, None]
        # ray p + t·u meets segment o + u'·e where t = (o × e)/(u × e), u' = (o × u)/(u × e):
        # rows u_x·e_y, u_y·e_x, u_y·o_x, u_x·o_y, shape (4, R, M)
        prod = np.array((cos, sin, sin, cos))[:, :, None] * w[:, None]
        denom_num = prod[0::2] - prod[1::2]  # u × e and o × u, (2, R, M)
        cross = w[2:] * w[:2]  # o_x·e_y, o_y·e_x
        # per ray and segment t, u', -u', |u × e|: a hit has each >= its RAY_HIT_MIN
        q = np.empty((4, *denom_num.shape[1:]))
        with np.errstate(divide="ignore", invalid="ignore"):  # parallel ones fail |u × e|
            np.divide(cross[0] - cross[1], denom_num[0], out=q[0])
            np.divide(denom_num[1], denom_num[0], out=q[1])
        np.negative(q[1], out=q[2])
        np.abs(denom_num[0], out=q[3])
        hit = (q >= RAY_HIT_MIN).all(axis=0)
        result: list[float] = np.min(q[0], axis=1, where=hit, initial=max_range).tolist()
        return result


@lru_cache(maxsize=64)
def road_geometry(net_file: Path) -> RoadGeometry:
    """The geometry of a network file, parsed once per process."""
    return RoadGeometry.from_net_file(net_file)
