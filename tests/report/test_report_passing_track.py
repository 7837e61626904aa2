"""The passing track and the frame strip, drawn from a hand-built trajectory (no SUMO)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from sumo_rl_drive.evaluation.evaluate import TRAJECTORY_COLUMNS
from sumo_rl_drive.report.passing_track import first_overtake, frame_strip, plot_passing_track
from sumo_rl_drive.report.run_report import write_report

NET = Path(__file__).resolve().parents[2] / "networks" / "ring-r200-lefthand.net.xml"
RING = 1770.0  # [m]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def trajectory(change_at_s: float | None, episode: int = 0, n: int = 200) -> pd.DataFrame:
    """The ego (traveling lane at +1.75 m, left-hand ring) and one slower car ahead.

    With ``change_at_s`` the ego moves over 2 s to the passing lane (-1.75 m), crossing
    the lane line at ``change_at_s``.
    """
    rows = []
    for k in range(1, n + 1):
        t = round(0.1 * k, 6)
        s = (1700.0 + 3.0 * k) % RING  # 108 km/h, across the ring's wrap
        lat = 1.75
        if change_at_s is not None:
            lat = float(np.clip(1.75 * (change_at_s - t), -1.75, 1.75))
        rows.append({"episode": episode, "t": t, "vehicle": "ego", "is_ego": 1, "ring_s": s,
                     "lateral_m": lat, "x": 0.0, "y": 0.0, "speed_kmh": 108.0,
                     "lane": 0 if lat > 0 else 1})  # fmt: skip
        cs = (1730.0 + 2.5 * k) % RING  # 90 km/h
        rows.append(
            {
                "episode": episode,
                "t": t,
                "vehicle": "c1",
                "is_ego": 0,
                "ring_s": cs,
                "lateral_m": 1.75,
                "x": 0.0,
                "y": 0.0,
                "speed_kmh": 90.0,
                "lane": 0,
            }
        )
    return pd.DataFrame(rows, columns=TRAJECTORY_COLUMNS)


def on_the_ring(traj: pd.DataFrame) -> pd.DataFrame:
    """Fill x, y from the shipped network so the frames show the cars on the road."""
    from sumo_rl_drive.sim.road import road_geometry

    g = road_geometry(NET)
    xy = [g.point_at(s, d)[:2] for s, d in zip(traj["ring_s"], traj["lateral_m"], strict=True)]
    return traj.assign(x=[p[0] for p in xy], y=[p[1] for p in xy])


def test_first_overtake_none_without_a_lane_change() -> None:
    assert first_overtake(trajectory(None)) is None


def test_first_overtake_is_the_first_passing_lane_step() -> None:
    traj = pd.concat([trajectory(None, episode=0), trajectory(8.05, episode=1)])
    assert first_overtake(traj) == (1, pytest.approx(8.1))


def test_a_change_back_is_not_an_overtake() -> None:
    traj = trajectory(None)
    traj.loc[traj["is_ego"] == 1, "lane"] = 1  # starts in the passing lane...
    traj.loc[(traj["is_ego"] == 1) & (traj["t"] > 5.0), "lane"] = 0  # ...and returns
    assert first_overtake(traj) is None


def test_no_passing_track_without_a_lane_change(tmp_path: Path) -> None:
    out = tmp_path / "passing_track.png"
    assert plot_passing_track(trajectory(None), out, RING) is None
    assert not out.exists()


def test_passing_track_png(tmp_path: Path) -> None:
    out = tmp_path / "passing_track.png"
    assert plot_passing_track(trajectory(8.05), out, RING) == out
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert out.stat().st_size > 5000
    assert [p.name for p in tmp_path.iterdir()] == ["passing_track.png"]  # no temp files


def test_frame_strip_none_without_a_lane_change(tmp_path: Path) -> None:
    out = tmp_path / "frames.png"
    assert frame_strip(trajectory(None), NET, out) is None
    assert not out.exists()


def test_frame_strip_stacks_one_frame_per_time(tmp_path: Path) -> None:
    from PIL import Image

    from sumo_rl_drive.env.render import HEIGHT_PX, WIDTH_PX

    traj = on_the_ring(trajectory(10.05))  # first passing-lane step at t = 10.1 s
    out = tmp_path / "frames.png"
    assert frame_strip(traj, NET, out, frames=6, spacing_s=2.0) == out
    assert out.read_bytes()[:8] == PNG_MAGIC
    with Image.open(out) as im:
        # t = 4.1 ... 14.1 s: all six inside the 20 s trajectory, each padded by 4 px
        assert im.size == (WIDTH_PX, 6 * (HEIGHT_PX + 4))


def test_frame_strip_skips_times_outside_the_trajectory(tmp_path: Path) -> None:
    from PIL import Image

    from sumo_rl_drive.env.render import HEIGHT_PX

    traj = on_the_ring(trajectory(3.05))  # change at 3.1 s: frames before t = 0 missing
    out = tmp_path / "frames.png"
    assert frame_strip(traj, NET, out, frames=6, spacing_s=2.0) == out
    with Image.open(out) as im:
        assert im.size[1] == 4 * (HEIGHT_PX + 4)  # 1.1, 3.1, 5.1, 7.1 s


def _evaluation_folder(run: Path, traj: pd.DataFrame) -> None:
    traj.to_csv(run / "trajectory.csv", index=False)
    (run / "evaluation.yaml").write_text(f"network: {NET}\nring_length_m: {RING}\n")


def test_report_of_an_evaluation_folder(tmp_path: Path) -> None:
    _evaluation_folder(tmp_path, on_the_ring(trajectory(10.05)))
    paths = write_report(tmp_path)
    assert [p.name for p in paths] == ["passing_track.png", "overtake_frames.png"]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)


def test_report_of_an_evaluation_without_a_lane_change(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _evaluation_folder(tmp_path, on_the_ring(trajectory(None)))
    assert write_report(tmp_path) == []  # a valid evaluation, nothing to draw: no error
    assert "never changed to the passing lane" in capsys.readouterr().out


def test_report_draws_the_end_of_the_worst_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    traj = pd.concat([trajectory(10.05, episode=0), trajectory(None, episode=1, n=120)])
    _evaluation_folder(tmp_path, on_the_ring(traj))
    pd.DataFrame(
        {
            "policy": "a3c",
            "episode": [0, 1],
            "seed": [1000, 1001],
            "return": [180.0, 95.5],
            "collisions": [0, 1],
            "offroad": [0, 0],
        }  # fmt: skip
    ).to_csv(tmp_path / "evaluation.csv", index=False)
    from sumo_rl_drive.report import passing_track

    drawn: list[tuple[int, float, str]] = []
    real = passing_track.plot_track

    def spy(traj: pd.DataFrame, out: Path, ring: float, ep: int, t: float, *rest: Any) -> Any:
        drawn.append((ep, t, rest[-1]))
        return real(traj, out, ring, ep, t, *rest)

    monkeypatch.setattr(passing_track, "plot_track", spy)
    paths = write_report(tmp_path)
    assert [p.name for p in paths] == [
        "passing_track.png",
        "overtake_frames.png",
        "worst_episode_track.png",
        "worst_episode_frames.png",
    ]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)
    ep, t, title = drawn[-1]
    assert ep == 1 and t == pytest.approx(12.0 - 8.0)  # centred 8 s before its end at 12 s
    assert title.startswith("worst episode 1 (seed 1001, return 96): last 16 s to the collision")
