"""The racing line (no SUMO: a course's network file only) and the driver on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.evaluation.evaluate import evaluate
from sumo_rl_drive.policies.curve_speed import speed_profile
from sumo_rl_drive.policies.racing_line import racing_line
from sumo_rl_drive.sim.road import road_geometry
from sumo_rl_drive.vehicle.model import VehicleParams

ROOT = Path(__file__).resolve().parents[2]
COURSE = ROOT / "networks" / "course-03-lefthand.net.xml"


def test_the_line_stays_within_its_band_and_bends_less_than_the_centreline() -> None:
    g = road_geometry(COURSE)
    line = racing_line(g, 3.0)
    assert np.abs(line.offset).max() <= 3.0 + 1e-6
    assert np.abs(line.offset).max() > 2.9  # it uses the band: the inside of corners
    s, k = g.curvature_table(spacing=4.0)
    assert np.mean(line.curvature**2) < np.mean(k**2)
    assert line.step.sum() < g.length  # shorter: the corners are cut
    # and on the same grip (the baseline's shares) a lap of its profile is 5 % faster
    params = VehicleParams(friction_mu=1.0)
    centre = speed_profile(s, k, g.length, params)
    on_line = speed_profile(line.s, line.curvature, g.length, params, step=line.step)
    assert (line.step / on_line).sum() < 0.95 * (g.length / len(s) / centre).sum()
    # the driver's plan, braking and cornering sharing the grip: slower, still 5 % ahead
    shared = speed_profile(line.s, line.curvature, g.length, params, step=line.step, combined=True)
    assert np.all(shared <= on_line + 1e-12)
    assert (line.step / shared).sum() < 0.95 * (g.length / len(s) / centre).sum()
    assert not line.offset.flags.writeable  # shared by the cache


def test_an_even_step_is_the_default_and_the_friction_circle_only_slows() -> None:
    s = np.arange(0.0, 1000.0, 2.0)
    k = np.where(s < 700, np.clip((s - 300) / 200, 0, 1) / 60.0, 0.0)  # a corner's gradual entry
    params = VehicleParams(friction_mu=1.0)
    plain = speed_profile(s, k, 1000.0, params)
    even = speed_profile(s, k, 1000.0, params, step=np.full(len(s), 2.0))
    np.testing.assert_array_equal(plain, even)
    combined = speed_profile(s, k, 1000.0, params, combined=True)
    assert np.all(combined <= plain + 1e-12)
    assert np.any(combined < plain - 0.5)  # braking where the corner has begun: less grip


def test_the_racing_line_is_refused_on_a_highway(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="racing-line: .* is not a circuit"):
        evaluate("racing-line", "highway", episodes=1, seed=1, out_dir=tmp_path / "x")
    assert not (tmp_path / "x").exists()


@pytest.mark.sumo
def test_the_racing_line_laps_faster_than_the_centreline(tmp_path: Path) -> None:
    laps = {}
    for policy in ("curve-speed", "racing-line"):
        table = evaluate(
            policy,
            ROOT / "routes" / "circuits" / "course-03.yaml",
            episodes=1,
            seed=1,
            out_dir=tmp_path / policy,
            length_s=110.0,  # one lap from the start at 60 km/h
        )
        row = table.iloc[0]
        assert row["offroad"] == 0 and row["laps"] == 1
        laps[policy] = row["best_lap_s"]
    assert laps["racing-line"] < 0.97 * laps["curve-speed"]
    trajectory = np.loadtxt(tmp_path / "racing-line" / "trajectory.csv", delimiter=",",
                            skiprows=1, usecols=5)  # fmt: skip
    assert np.abs(trajectory).max() > 2.5  # lateral_m: off the centreline, in the corners
