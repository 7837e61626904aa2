"""Course files: parsing, the closing biarc, the clearance check and the built network."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sumo_rl_drive.cli import main
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.sim.course import (
    CourseSpec,
    Piece,
    _walk,
    arc,
    centreline,
    closing_pieces,
    load_course,
)
from sumo_rl_drive.sim.road import RoadGeometry

COURSE = """\
name: test-course
segments:
  - straight: 600
  - arc: [120, 90]
  - straight: 150
  - hairpin: [15, left]
  - straight: 100
  - arc: [40, -180]
  - straight: 200
  - s_curve: [100, 30]
  - arc: [80, 90]
  - straight: 400
  - arc: [100, 90]
  - straight: 200
"""


@pytest.mark.parametrize(
    "end",
    [(-50.0, 13.4, math.radians(330)), (-200.0, 150.0, math.radians(270)), (-5.0, 0.0, 0.0),
     (-80.0, -30.0, math.radians(20))],
)  # fmt: skip
def test_the_biarc_ends_on_the_start_line_heading_east(end: tuple[float, float, float]) -> None:
    closing = closing_pieces(*end)
    assert len(closing) == 2
    _, (x, y, h) = _walk(closing, *end)
    assert math.hypot(x, y) < 1e-6
    assert abs(math.remainder(h, 2 * math.pi)) < 1e-9


def test_an_end_ahead_of_the_start_heading_east_cannot_close() -> None:
    with pytest.raises(ConfigError, match=r"ends at \(629, -195\) m heading 0 deg"):
        closing_pieces(629.0, -195.0, 0.0)


def test_a_course_file_reads_into_pieces(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(COURSE, encoding="utf-8")
    spec = load_course(path)
    assert spec.name == "test-course" and spec.track_width_m == 12.0
    assert spec.pieces[0] == Piece(600.0)
    assert spec.pieces[3] == arc(15.0, 180.0)
    assert spec.pieces[7:9] == (arc(100.0, 30.0), arc(100.0, -30.0))  # the S-curve
    pts = centreline(spec)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 2.0 + 1e-9  # shape points ≤ 2 m apart


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("segments:\n  - spiral: 3\n", r"segments\[0\]: unknown piece 'spiral'"),
        ("segments:\n  - arc: [8, 90]\n", r"segments\[0\]: radius 8 must be >= 12 m"),
        ("segments:\n  - straight: -5\n", r"segments\[0\]: straight -5 must be > 0 m"),
        ("segments:\n  - hairpin: [20, up]\n", r"hairpin: \[radius, left\|right\]"),
        ("track_width_m: 30\nsegments:\n  - straight: 5\n", r"track_width_m 30 must be in"),
        ("name: x\n", "needs 'segments:'"),
        ("segments: []\nlanes: 2\n", "unknown field 'lanes'"),
    ],
)
def test_a_bad_course_file_is_one_line_naming_the_piece(tmp_path: Path, body: str,
                                                         message: str) -> None:  # fmt: skip
    path = tmp_path / "bad.yaml"
    path.write_text(body, encoding="utf-8")
    with pytest.raises(ConfigError, match=message):
        load_course(path)


def test_parts_of_the_track_too_close_together_are_refused() -> None:
    # out 300 m east, a 12 m hairpin (24 m between the straights: clear of 18 m), then an
    # S-curve toward the outbound straight: 17 m apart on the way back
    spec = CourseSpec(
        "squeezed",
        (Piece(300.0), arc(12.0, 180.0), arc(60.0, 20.0), arc(60.0, -20.0), Piece(300.0),
         arc(100.0, 180.0)),
    )  # fmt: skip
    with pytest.raises(ConfigError, match=r"apart \(< 18.0 m, 1.5 track widths\)"):
        centreline(spec)


def test_network_build_course_writes_a_ring_layout_net(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(COURSE, encoding="utf-8")
    rc = main(["network", "build", "--course", str(path), "--side", "left", "--out",
               str(tmp_path)])  # fmt: skip
    assert rc == 0
    line = capsys.readouterr().out
    assert "1 hairpin(s)" in line and "radii 15-" in line
    net = tmp_path / "test-course-lefthand.net.xml"
    g = RoadGeometry.from_net_file(net)
    expected = float(np.hypot(*np.diff(np.vstack([pts := centreline(load_course(path)),
                                                  pts[:1]]), axis=0).T).sum())  # fmt: skip
    assert g.length == pytest.approx(expected, rel=0.005)
    assert g.half_width == pytest.approx(6.0)  # two 6 m lanes: a 12 m track
    s, k = g.curvature_table()
    assert 1 / np.abs(k).max() == pytest.approx(15.0, rel=0.1)  # the hairpin


def test_the_circuit_figure_finds_the_hairpin_and_the_s_curve() -> None:
    import pandas as pd

    from sumo_rl_drive.report.circuit_line import apex_offset_m, course_features

    root = Path(__file__).resolve().parents[2]
    g = RoadGeometry.from_net_file(root / "networks" / "test-course-lefthand.net.xml")
    features = {f.name: f for f in course_features(g)}
    assert set(features) == {"hairpin", "S-curve"}
    hairpin = features["hairpin"]
    assert 40.0 < hairpin.end - hairpin.start < 60.0  # 15 m radius: 47 m of 180 deg
    s_table, k_table = g.curvature_table(spacing=1.0)
    k_apex = float(np.interp(hairpin.apex, s_table, k_table))
    assert 1 / abs(k_apex) == pytest.approx(15.0, rel=0.05)
    # a pass 2 m to the left of the centreline: the inside of this left-hand hairpin
    assert g.curvature(hairpin.apex) > 0
    s = np.arange(hairpin.start, hairpin.end, 1.0)
    xy = np.array([g.point_at(float(v), 2.0)[:2] for v in s])
    passed = pd.DataFrame({"x": xy[:, 0], "y": xy[:, 1]})
    assert apex_offset_m(g, passed, hairpin) == pytest.approx(2.0, abs=0.05)
