"""Fixed-schema CSV logs, their repair for resuming, and the training report's windows."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from sumo_rl_drive.report.csv_log import (
    EPISODE_COLUMNS,
    PROGRESS_COLUMNS,
    CsvLog,
    TrainingReport,
    repair_csv,
)

COLS = ("global_step", "value")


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


def test_header_once_rows_flushed_and_appended_on_reopen(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    log = CsvLog(path, COLS)
    log.write({"global_step": 1, "value": 0.5})
    assert path.read_text() == "global_step,value\n1,0.5\n"  # flushed while still open
    log.close()
    with CsvLog(path, COLS) as again:
        again.write({"global_step": 2, "value": None})
    assert path.read_text() == "global_step,value\n1,0.5\n2,\n"


def test_rows_must_match_the_schema(tmp_path: Path) -> None:
    with CsvLog(tmp_path / "log.csv", COLS) as log:
        with pytest.raises(ValueError, match="missing"):
            log.write({"global_step": 1})
        with pytest.raises(ValueError, match="extra"):
            log.write({"global_step": 1, "value": 2, "other": 3})
    with pytest.raises(ValueError, match="header"):
        CsvLog(tmp_path / "log.csv", ("global_step", "other"))


def test_repair_drops_torn_line_and_rows_beyond_the_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text("global_step,value\n10,a\n30,b\n20,c\n40,d\n25,e\n35,f")  # torn last
    assert repair_csv(path, COLS, max_global_step=25) == 3
    assert path.read_text() == "global_step,value\n10,a\n20,c\n25,e\n"
    with CsvLog(path, COLS) as log:
        log.write({"global_step": 26, "value": "g"})
    assert [r["value"] for r in _rows(path)] == ["a", "c", "e", "g"]


def test_repair_drops_rows_with_the_wrong_field_count(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text("global_step,value\n1,a\n2\n3,c\n")
    assert repair_csv(path, COLS, 100) == 2


def test_repair_of_missing_or_headerless_file_and_wrong_header(tmp_path: Path) -> None:
    assert repair_csv(tmp_path / "none.csv", COLS, 5) == 0
    torn = tmp_path / "torn.csv"
    torn.write_text("global_st")
    assert repair_csv(torn, COLS, 5) == 0 and not torn.exists()
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="header"):
        repair_csv(other, COLS, 5)


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _episode(report: TrainingReport, step: int, ret: float, collisions: int) -> None:
    report.episode(
        worker=0,
        global_step=step,
        steps=10,
        sim_time_s=1.0,
        ret=ret,
        end="collision" if collisions else "time_limit",
        collisions=collisions,
        mean_speed_kmh=90.0,
    )


def test_training_report_windows(tmp_path: Path) -> None:
    clock = _Clock()
    report = TrainingReport(tmp_path, 100, wall_clock=clock)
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


def test_training_report_continues_counts_after_resume(tmp_path: Path) -> None:
    report = TrainingReport(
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
