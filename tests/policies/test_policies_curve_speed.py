"""The circuits' curve-speed baseline: its speed profile (no SUMO) and a lap of a course."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sumo_rl_drive.evaluation.evaluate import evaluate
from sumo_rl_drive.policies.curve_speed import speed_profile
from sumo_rl_drive.report.run_report import write_report
from sumo_rl_drive.sim.course import MIN_RADIUS_M
from sumo_rl_drive.vehicle.model import G, VehicleParams

ROOT = Path(__file__).resolve().parents[2]


def test_the_profile_corners_at_the_grip_and_brakes_ahead_of_the_curve() -> None:
    # a 1000 m loop: 600 m straight, then a curve of radius 50 m for 400 m
    s = np.arange(0.0, 1000.0, 1.0)
    k = np.where(s < 600.0, 0.0, 1 / 50.0)
    params = VehicleParams(friction_mu=1.0, max_speed=70.0)
    v = speed_profile(s, k, 1000.0, params, lateral=0.9, braking=0.6)
    v_curve = math.sqrt(0.9 * G * 50.0)
    assert v[700] == pytest.approx(v_curve)
    # braking at 0.6 g into the curve: v² = v_c² + 2·b·d, d metres before it
    for d in (10, 50, 100):
        assert v[600 - d] == pytest.approx(math.sqrt(v_curve**2 + 2 * 0.6 * G * d), rel=1e-6)
    assert v.max() < params.max_speed  # 600 m at 0.6 g from the curve's speed is not enough
    # out of the curve (across the start line) at the car's traction limit, 4 m/s² < 0.6 g
    assert v[5] == pytest.approx(math.sqrt(v_curve**2 + 2 * params.max_accel * 6), rel=1e-9)


def test_less_grip_means_slower_corners() -> None:
    s = np.arange(0.0, 500.0, 1.0)
    k = np.full_like(s, 1 / 100.0)
    wet = speed_profile(s, k, 500.0, VehicleParams(friction_mu=0.5))
    dry = speed_profile(s, k, 500.0, VehicleParams(friction_mu=1.0))
    np.testing.assert_allclose(dry / wet, math.sqrt(2.0))


def test_a_preview_caps_the_speed_at_what_brakes_to_a_hairpin_within_it() -> None:
    s = np.arange(0.0, 4000.0, 1.0)  # a 3 km straight, then a sweeper of radius 500 m
    k = np.where(s < 3000.0, 0.0, 1 / 500.0)
    params = VehicleParams(friction_mu=1.0, max_speed=70.0)
    blind = speed_profile(s, k, 4000.0, params, braking=0.85)
    capped = speed_profile(s, k, 4000.0, params, braking=0.85, preview_m=180.0)
    top = math.sqrt(0.9 * G * MIN_RADIUS_M + 2 * 0.85 * G * 180.0)  # 55.7 m/s, 201 km/h
    assert blind.max() == pytest.approx(70.0) and capped.max() == pytest.approx(top)
    np.testing.assert_array_equal(np.minimum(blind, top), capped)  # nothing else changes


@pytest.mark.sumo
def test_it_laps_a_course_on_the_track(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    table = evaluate(
        "curve-speed",
        ROOT / "routes" / "circuits" / "course-03.yaml",
        episodes=1,
        seed=1,
        out_dir=tmp_path / "cs",
        length_s=150.0,
    )
    row = table.iloc[0]
    assert row["offroad"] == 0 and row["sim_time_s"] == pytest.approx(150.0)
    assert row["laps"] >= 1
    assert 40.0 < row["best_lap_s"] < 150.0
    # report draws the line through the hairpin and the S-curve and prints the apexes
    assert write_report(tmp_path / "cs") == [tmp_path / "cs" / "circuit_line.png"]
    printed = capsys.readouterr().out
    assert "hairpin apex:" in printed and "S-curve apex:" in printed


@pytest.mark.sumo
def test_report_says_why_a_short_run_has_no_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    evaluate(
        "curve-speed",
        ROOT / "routes" / "circuits" / "test-course.yaml",
        episodes=1,
        seed=1,
        out_dir=tmp_path / "cs",
        length_s=5.0,  # 5 s from the start line: no hairpin, no S-curve yet
    )
    assert write_report(tmp_path / "cs") == []
    assert "passed neither the course's hairpin nor its S-curve" in capsys.readouterr().err
