"""Fixed-schema CSV logs and their repair for resuming."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from sumo_rl_drive.report.csv_log import CsvLog, repair_csv

COLS = ("global_step", "value")


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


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
