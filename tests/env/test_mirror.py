"""The mirror image of a state (``distil --mirror``): what the mirrored course shows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sumo_rl_drive.cli import main
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.observation import OBS_SIZE, mirror_observation
from sumo_rl_drive.env.settings import ObservationSettings
from sumo_rl_drive.policies.curve_speed import CurveSpeedDriver

COURSE = """\
name: {name}
segments:
  - straight: 300
  - arc: [120, {a}90]
  - straight: 150
  - hairpin: [15, {side}]
  - straight: 100
  - arc: [40, {b}180]
  - straight: 200
  - s_curve: [100, {a}30]
  - arc: [80, {a}90]
  - straight: 400
  - arc: [100, {a}90]
  - straight: 200
"""
SCENARIO = """\
name: {name}
circuit: true
network: {{file: {net}, driving_side: left}}
traffic:
  traveling: {{speed_kmh: 100, density_per_km: 0}}
  passing: {{speed_kmh: 150, density_per_km: 0}}
ego:
  start: {{lane: {lane}, position_m: 200, speed_kmh: 60}}
  action_scale: {{accel_x: 10.0, accel_y: 12.0}}
  vehicle: {{friction_mu: 1.0}}
episode: {{length_s: 30, step_length_s: 0.1}}
reward: circuit-paper
"""
FAN = [-90, -40, -15, -5, -1, 1, 5, 15, 40, 90]
PREVIEW = [0, 10, 30, 60, 100, 150, 250]  # the curvature preview's windows (6 values)


def test_mirroring_twice_gives_the_observation_back() -> None:
    obs = np.random.default_rng(0).standard_normal((5, OBS_SIZE)).astype(np.float32)
    np.testing.assert_array_equal(mirror_observation(mirror_observation(obs)), obs)
    assert not np.array_equal(mirror_observation(obs), obs)


def _scenario(tmp_path: Path, name: str, a: str, side: str, lane: str) -> Path:
    course = tmp_path / f"{name}.yaml"
    course.write_text(
        COURSE.format(name=name, a=a, b="" if a else "-", side=side), encoding="utf-8"
    )
    rc = main(["network", "build", "--course", str(course), "--side", "left", "--out",
               str(tmp_path)])  # fmt: skip
    assert rc == 0
    path = tmp_path / f"{name}-scenario.yaml"
    net = tmp_path / f"{name}-lefthand.net.xml"
    path.write_text(SCENARIO.format(name=name, net=net, lane=lane), encoding="utf-8")
    return path


@pytest.mark.sumo
def test_the_mirrored_course_shows_the_mirrored_observation(tmp_path: Path) -> None:
    # the same course turning the other way; the ego starts in the other half of the track
    plain = _scenario(tmp_path, "plain", "", "left", "traveling")
    mirrored = _scenario(tmp_path, "mirrored", "-", "right", "passing")
    plain_obs, actions = _drive(plain, None)  # the baseline's 30 s from 200 m: two curves
    mirrored_obs, _ = _drive(mirrored, actions * np.array([1, -1], np.float32))
    assert len(plain_obs) == len(mirrored_obs) == 301
    assert plain_obs.shape[1] == OBS_SIZE + len(PREVIEW) - 1
    assert np.abs(plain_obs[:, OBS_SIZE:]).max() > 0.5  # the preview saw the curves
    np.testing.assert_allclose(mirror_observation(plain_obs), mirrored_obs, atol=1e-5)


def _drive(scenario: Path, actions: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The observations and actions of one episode driven with ``actions`` (None: by the
    curve-speed baseline); one SUMO per process: one env at a time."""
    env = HighwayCruiseEnv(
        scenario, action_frame="road", observation=ObservationSettings(FAN, PREVIEW)
    )
    driver = CurveSpeedDriver()
    try:
        obs, taken = [env.reset(seed=1)[0]], []
        for i in range(300):
            taken.append(driver.act(env) if actions is None else actions[i])
            obs.append(env.step(taken[-1])[0])
    finally:
        env.close()
    return np.array(obs), np.array(taken)
