"""The run statistics' windows and the two CSVs' schemas (defined by their record types)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS, EpisodeRecord
from sumo_rl_drive.a3c.run_stats import LEARNER_COLUMNS, PROGRESS_COLUMNS, RunStatistics
from sumo_rl_drive.a3c.update import UpdateStats


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_schemas_are_the_documented_ones() -> None:
    assert EPISODE_COLUMNS == (
        "worker",
        "episode",
        "global_step",
        "steps",
        "sim_time_s",
        "return",
        "end",
        "collisions",
        "mean_speed_kmh",
        "wall_time_s",
    )
    assert PROGRESS_COLUMNS == (
        "global_step",
        "episodes",
        "sim_time_s",
        "mean_return",
        "collisions_per_1000s",
        "steps_per_s",
        "wall_time_s",
    )


def test_an_episode_row_is_its_record() -> None:
    record = EpisodeRecord(1, 0, 40, 40, 4.0000001, 12.5, "time_limit", 0, 88.0, 0.0)
    row = record.numbered(episode=3, wall_time_s=9.87654).row()
    assert list(row) == list(EPISODE_COLUMNS)
    assert row["episode"] == 3 and row["return"] == 12.5 and row["wall_time_s"] == 9.877
    assert row["sim_time_s"] == 4.0


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _episode(report: RunStatistics, step: int, ret: float, collisions: int) -> None:
    end = "collision" if collisions else "time_limit"
    report.episode(EpisodeRecord(0, 0, step, 10, 1.0, ret, end, collisions, 90.0, 0.0))


def test_run_statistics_windows(tmp_path: Path) -> None:
    clock = _Clock()
    report = RunStatistics(tmp_path, 100, wall_clock=clock)
    report.add_sim_time(40.0)
    _episode(report, 30, 2.0, 1)
    _episode(report, 60, 4.0, 0)
    clock.t = 2.0
    assert not report.maybe_report(99)
    assert report.maybe_report(100)
    report.add_sim_time(500.0)
    clock.t = 3.0
    assert report.maybe_report(250)  # one row, at the highest multiple passed
    _episode(report, 260, 9.0, 1)
    report.add_sim_time(250.0)
    clock.t = 4.0
    report.final_report(270)
    report.close()
    rows = _rows(tmp_path / "progress.csv")
    assert [r["global_step"] for r in rows] == ["100", "200", "270"]
    assert [r["episodes"] for r in rows] == ["2", "2", "3"]
    assert [float(r["sim_time_s"]) for r in rows] == [40.0, 540.0, 790.0]
    assert rows[0]["mean_return"] == "3.0" and rows[1]["mean_return"] == ""
    assert [float(r["collisions_per_1000s"]) for r in rows] == [25.0, 0.0, 4.0]
    assert [float(r["steps_per_s"]) for r in rows] == [50.0, 150.0, 20.0]
    assert [float(r["wall_time_s"]) for r in rows] == [2.0, 3.0, 4.0]
    episodes = _rows(tmp_path / "episodes.csv")
    assert [r["episode"] for r in episodes] == ["1", "2", "3"]
    assert report.cumulative_collision_rate() == pytest.approx(1000 * 2 / 790)
    assert report.recent_mean_return() == pytest.approx(5.0)


def test_run_statistics_continues_counts_after_resume(tmp_path: Path) -> None:
    report = RunStatistics(
        tmp_path,
        100,
        global_step=200,
        episodes=7,
        collisions=1,
        sim_time_s=50.0,
        wall_clock=_Clock(),
    )
    assert not report.maybe_report(200)
    _episode(report, 210, 1.0, 0)
    report.final_report(210)
    report.close()
    assert _rows(tmp_path / "episodes.csv")[0]["episode"] == "8"
    (row,) = _rows(tmp_path / "progress.csv")
    assert (row["global_step"], row["episodes"]) == ("210", "8")


def test_learner_rows_average_the_applied_updates_per_step(tmp_path: Path) -> None:
    clock = _Clock()
    report = RunStatistics(tmp_path, 100, wall_clock=clock)
    report.add_rollout(10, 1.0, UpdateStats(-2.0, 4.0, 1.5, 3.0, 5.0, 0.25))
    report.add_rollout(20, 2.0, UpdateStats(-8.0, 4.0, 0.5, 1.0, 3.0, 0.75))
    nan = float("nan")
    report.add_rollout(5, 0.5, UpdateStats(nan, nan, nan, nan, nan))  # skipped: non-finite
    report.add_rollout(5, 0.5, None)  # a rollout without an update's figures
    clock.t = 1.0
    assert report.maybe_report(100)
    report.final_report(150)  # a window with no updates: empty means
    report.close()
    rows = _rows(tmp_path / "learner.csv")
    assert list(rows[0]) == list(LEARNER_COLUMNS)
    first, second = rows
    assert (first["global_step"], first["updates"]) == ("100", "3")
    assert float(first["skipped_fraction"]) == pytest.approx(1 / 3)
    assert float(first["policy_loss"]) == pytest.approx((-0.2 - 0.4) / 2)  # per step
    assert float(first["value_loss"]) == pytest.approx((0.4 + 0.2) / 2)
    assert float(first["entropy"]) == pytest.approx(1.0)
    assert float(first["actor_grad_norm"]) == pytest.approx(2.0)
    assert float(first["critic_grad_norm"]) == pytest.approx(4.0)
    assert float(first["value_mean"]) == pytest.approx(0.5)
    assert second["updates"] == "0" and second["skipped_fraction"] == second["entropy"] == ""
    assert float(_rows(tmp_path / "progress.csv")[0]["sim_time_s"]) == pytest.approx(4.0)
