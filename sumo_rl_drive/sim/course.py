"""Circuit courses: straights and arcs from a course file, closed by a biarc, as a network.

A course file (YAML) lists the pieces driven from the start line, heading east::

    name: course-01
    track_width_m: 12        # optional, 10-15 (TORCS-like); default 12
    segments:
      - straight: 600        # [m]
      - arc: [120, 90]       # radius [m], angle [deg], + left / - right
      - s_curve: [60, 50]    # an arc of +50 deg and one of -50 deg, radius 60 m
      - hairpin: [15, left]  # a 180-deg arc of radius 15 m

The last piece usually ends near, but not at, the start: two arcs (a biarc, tangent where
they meet) join its end to the start line, so any list closes. The closing arcs must not
be tighter than :data:`MIN_RADIUS_M`, and no two parts of the track may come closer than
:data:`CLEARANCE` track widths (centreline to centreline); either is a one-line
``ConfigError``.

The network is the ring's layout (:mod:`sumo_rl_drive.sim.network`): four edges in
driving order named as the ring's, each with two lanes of half the track width, so the
env, its road geometry (track position p = -1 / +1 at the edges) and the routes work on a
course unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sumo_rl_drive.atomic import atomic_write_text
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.output_files import check_output_dir
from sumo_rl_drive.sim.network import RING_EDGES, DrivingSide, edge_line, run_netconvert

MIN_RADIUS_M = 12.0
"""The tightest arc a course may have, the closing ones included [m]."""
CLEARANCE = 1.5
"""Parts of the track that are not neighbours along it stay this many track widths apart."""
SPACING_M = 2.0
"""Distance between the centreline's shape points [m]."""


@dataclass(frozen=True)
class Piece:
    """A straight (``radius_m`` None) or an arc of ``angle_deg`` (+ left)."""

    length_m: float  # along the centreline [m]
    radius_m: float | None = None

    @property
    def curvature(self) -> float:
        """Signed curvature [1/m], + turning left."""
        return (
            0.0 if self.radius_m is None else math.copysign(1.0 / abs(self.radius_m), self.radius_m)
        )


@dataclass(frozen=True)
class CourseSpec:
    """A course: its pieces from the start line and the track's width."""

    name: str
    pieces: tuple[Piece, ...]
    track_width_m: float = 12.0

    @property
    def stem(self) -> str:
        """File stem of the course's sources and network."""
        return self.name


def arc(radius_m: float, angle_deg: float) -> Piece:
    """An arc of ``radius_m`` turning ``angle_deg`` (+ left)."""
    return Piece(abs(radius_m) * math.radians(abs(angle_deg)), math.copysign(radius_m, angle_deg))


def load_course(path: Path) -> CourseSpec:
    """Read a course file (see the module docstring).

    Raises:
        ConfigError: unreadable file, unknown or malformed piece, radius under
            :data:`MIN_RADIUS_M`, width outside 10-15 m. The message names the piece.
    """
    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: not a readable course file ({type(e).__name__})") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("segments"), list):
        raise ConfigError(f"{path}: a course file needs 'segments:', a list of pieces")
    unknown = set(raw) - {"name", "track_width_m", "segments"}
    if unknown:
        raise ConfigError(f"{path}: unknown field {sorted(unknown)[0]!r}")
    width = _number(raw.get("track_width_m", 12.0), f"{path}: track_width_m")
    if not 10.0 <= width <= 15.0:
        raise ConfigError(f"{path}: track_width_m {width:g} must be in [10, 15] m")
    pieces: list[Piece] = []
    for k, seg in enumerate(raw["segments"]):
        pieces += _pieces(seg, f"{path}: segments[{k}]")
    if not pieces:
        raise ConfigError(f"{path}: segments: at least one piece")
    return CourseSpec(str(raw.get("name", Path(path).stem)), tuple(pieces), width)


def _pieces(seg: Any, where: str) -> list[Piece]:
    if not isinstance(seg, dict) or len(seg) != 1:
        raise ConfigError(f"{where}: one of straight, arc, s_curve, hairpin per entry")
    kind, value = next(iter(seg.items()))
    if kind == "straight":
        length = _number(value, f"{where}: straight")
        if length <= 0:
            raise ConfigError(f"{where}: straight {length:g} must be > 0 m")
        return [Piece(length)]
    if kind == "hairpin":
        if not (isinstance(value, list) and len(value) == 2 and value[1] in ("left", "right")):
            raise ConfigError(f"{where}: hairpin: [radius, left|right]")
        radius = _radius(value[0], where)
        return [arc(radius, 180.0 if value[1] == "left" else -180.0)]
    if kind in ("arc", "s_curve"):
        if not (isinstance(value, list) and len(value) == 2):
            raise ConfigError(f"{where}: {kind}: [radius, angle]")
        radius = _radius(value[0], where)
        angle = _number(value[1], f"{where}: {kind} angle")
        if not 0 < abs(angle) <= 270:
            raise ConfigError(f"{where}: {kind} angle {angle:g} must be in (0, 270] deg, ±")
        return [arc(radius, angle)] if kind == "arc" else [arc(radius, angle), arc(radius, -angle)]
    raise ConfigError(f"{where}: unknown piece {kind!r}; allowed: straight, arc, s_curve, hairpin")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _radius(value: Any, where: str) -> float:
    radius = _number(value, f"{where}: radius")
    if radius < MIN_RADIUS_M:
        raise ConfigError(f"{where}: radius {radius:g} must be >= {MIN_RADIUS_M:g} m")
    return radius


# ---------------------------------------------------------------------- geometry
def _walk(
    pieces: tuple[Piece, ...] | list[Piece], x: float, y: float, h: float
) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Shape points every ~:data:`SPACING_M` along ``pieces`` from pose (x, y, h), the
    start point included, the end point excluded; and the end pose."""
    pts: list[tuple[float, float]] = []
    for p in pieces:
        n = max(int(math.ceil(p.length_m / SPACING_M)), 1)
        k = p.curvature
        for i in range(n):
            s = p.length_m * i / n
            pts.append(_advance(x, y, h, k, s)[:2])
        x, y, h = _advance(x, y, h, k, p.length_m)
    return np.asarray(pts, dtype=float).reshape(-1, 2), (x, y, h)


def _advance(x: float, y: float, h: float, k: float, s: float) -> tuple[float, float, float]:
    """The pose after ``s`` metres of constant curvature ``k`` from (x, y, h)."""
    if abs(k * s) < 1e-12:
        return x + s * math.cos(h), y + s * math.sin(h), h
    return (
        x + (math.sin(h + k * s) - math.sin(h)) / k,
        y - (math.cos(h + k * s) - math.cos(h)) / k,
        h + k * s,
    )


def closing_pieces(x: float, y: float, h: float) -> list[Piece]:
    """The biarc from pose (x, y, h) to the start pose (0, 0, 0): two arcs of equal
    tangent length, tangent to each other where they meet."""
    t1 = np.array([math.cos(h), math.sin(h)])
    t2 = np.array([1.0, 0.0])
    v = -np.array([x, y])
    if float(v @ v) < 1e-12 and abs(math.remainder(h, 2 * math.pi)) < 1e-9:
        return []
    t = t1 + t2
    denom = 2.0 * (1.0 - float(t1 @ t2))
    vt = float(v @ t)
    if denom < 1e-12:  # parallel tangents
        d = float(v @ v) / (4.0 * float(v @ t2)) if abs(float(v @ t2)) > 1e-12 else math.inf
    else:
        d = (-vt + math.sqrt(vt * vt + denom * float(v @ v))) / denom
    if not math.isfinite(d) or d <= 0:
        raise ConfigError(
            f"course: the last piece ends at ({x:.0f}, {y:.0f}) m heading "
            f"{math.degrees(math.remainder(h, 2 * math.pi)):.0f} deg, where two arcs cannot "
            "reach the start line (0, 0) heading east (0 deg): end the pieces behind it"
        )
    start, goal = np.array([x, y]), np.zeros(2)
    joint = (start + goal + d * (t1 - t2)) / 2
    first = _arc_between(start, h, joint)
    second = _arc_between(joint, h + first.length_m * first.curvature, goal)
    return [first, second]


def _arc_between(a: np.ndarray, h: float, b: np.ndarray) -> Piece:
    """The arc leaving ``a`` at heading ``h`` that reaches ``b``."""
    chord = b - a
    c = float(np.hypot(*chord))
    if c < 1e-9:
        return Piece(1e-9)
    tangent = np.array([math.cos(h), math.sin(h)])
    cross = tangent[0] * chord[1] - tangent[1] * chord[0]
    half = math.atan2(cross, float(tangent @ chord))  # half the arc's turn
    if abs(half) < 1e-9:
        return Piece(c)
    radius = c / (2.0 * math.sin(abs(half)))
    return Piece(radius * 2.0 * abs(half), math.copysign(radius, half))


def centreline(spec: CourseSpec) -> np.ndarray:
    """The closed course's shape points (N, 2) [m], the start line at (0, 0).

    Raises:
        ConfigError: a closing arc tighter than :data:`MIN_RADIUS_M`, or two parts of the
            track closer than :data:`CLEARANCE` track widths.
    """
    _, end = _walk(spec.pieces, 0.0, 0.0, 0.0)
    closing = closing_pieces(*end)
    for p in closing:
        if p.radius_m is not None and abs(p.radius_m) < MIN_RADIUS_M:
            raise ConfigError(
                f"course {spec.name}: closing it takes an arc of radius {abs(p.radius_m):.1f} m "
                f"(< {MIN_RADIUS_M:g}); end the last piece nearer the start, heading east"
            )
    pts, _ = _walk([*spec.pieces, *closing], 0.0, 0.0, 0.0)
    _check_clearance(spec, pts)
    return pts


def _check_clearance(spec: CourseSpec, pts: np.ndarray) -> None:
    """Raise if two parts of the track that are not neighbours come too close."""
    n = len(pts)
    s = np.arange(n) * (_length(pts) / n)
    total = _length(pts)
    limit = CLEARANCE * spec.track_width_m
    neighbours = math.pi * limit  # along-track distance within which closeness is a curve
    for i in range(0, n, 1):
        d = np.hypot(*(pts - pts[i]).T)
        along = np.abs(s - s[i])
        along = np.minimum(along, total - along)
        close = (d < limit) & (along > neighbours)
        if close.any():
            j = int(np.flatnonzero(close)[0])
            raise ConfigError(
                f"course {spec.name}: the track at {s[i]:.0f} m and at {s[j]:.0f} m from the "
                f"start is {d[j]:.1f} m apart (< {limit:.1f} m, {CLEARANCE:g} track widths)"
            )


def _length(pts: np.ndarray) -> float:
    closed = np.vstack([pts, pts[:1]])
    return float(np.hypot(*np.diff(closed, axis=0).T).sum())


# ---------------------------------------------------------------------- network
COURSE_SPEED_LIMIT = 400 / 3.6
"""Lane speed limit written into a course's network [m/s]: above any car's top speed."""


def net_filename(spec: CourseSpec, side: DrivingSide) -> str:
    """Name of a course's built network."""
    return f"{spec.stem}-{side}hand.net.xml"


def write_course_sources(spec: CourseSpec, out_dir: Path) -> tuple[Path, Path]:
    """Write the course's plain-XML nodes and edges (the ring's four edge ids, a quarter
    of the shape points each); returns (nod.xml, edg.xml)."""
    pts = centreline(spec)
    n = len(pts)
    cuts = [round(n * q / 4) for q in range(4)]
    nodes = {f"n{k}": tuple(pts[c]) for k, c in enumerate(cuts)}
    lines = []
    for k, eid in enumerate(RING_EDGES):
        first, last = cuts[k], cuts[(k + 1) % 4] if k < 3 else n
        shape = [*pts[first:last], pts[last % n]]
        text = " ".join(f"{x:.3f},{y:.3f}" for x, y in shape)
        lane_width = spec.track_width_m / 2
        lines.append(
            edge_line(eid, f"n{k}", f"n{(k + 1) % 4}", lane_width, COURSE_SPEED_LIMIT, text)
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    header = (
        f"<!-- Course {spec.name}: {_length(pts):.0f} m, track {spec.track_width_m:g} m, "
        "generated by `sumo-rl-drive network build` from a course file -->\n"
    )
    nod, edg = out_dir / f"{spec.stem}.nod.xml", out_dir / f"{spec.stem}.edg.xml"
    node_lines = [
        f'    <node id="{k}" x="{x:.3f}" y="{y:.3f}" type="priority"/>'
        for k, (x, y) in nodes.items()
    ]
    atomic_write_text(nod, header + "<nodes>\n" + "\n".join(node_lines) + "\n</nodes>\n")
    atomic_write_text(edg, header + "<edges>\n" + "\n".join(lines) + "\n</edges>\n")
    return nod, edg


def build_course(spec: CourseSpec, side: DrivingSide, out_dir: Path) -> Path:
    """Write the course's sources and build its network; returns the ``.net.xml``."""
    check_output_dir(out_dir, "--out", create=False)
    nod, edg = write_course_sources(spec, out_dir)
    return run_netconvert(nod, edg, out_dir / net_filename(spec, side), side)


def course_summary(spec: CourseSpec) -> str:
    """One line: length, radii, hairpins (≥ 150° at ≤ 25 m) and S-curves (two arcs of
    opposite turn in a row), the closing arcs included."""
    pts = centreline(spec)
    _, end = _walk(spec.pieces, 0.0, 0.0, 0.0)
    pieces = [*spec.pieces, *closing_pieces(*end)]
    radii = [abs(p.radius_m) for p in pieces if p.radius_m is not None]
    hairpins = sum(
        1
        for p in pieces
        if p.radius_m is not None
        and abs(p.radius_m) <= 25.0
        and p.length_m / abs(p.radius_m) >= math.radians(150)
    )
    s_curves = sum(
        1
        for a, b in zip(pieces, pieces[1:], strict=False)
        if a.radius_m is not None and b.radius_m is not None and a.radius_m * b.radius_m < 0
    )
    span = f"radii {min(radii):.0f}-{max(radii):.0f} m" if radii else "no curves"
    return f"{_length(pts):.0f} m, {span}, {hairpins} hairpin(s), {s_curves} S-curve(s)"
