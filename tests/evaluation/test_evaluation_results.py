"""``sumo-rl-drive results run`` and ``results table``: the README's evaluation table.

The table is checked on hand-written ``summary.csv`` files against the exact markdown;
one real run (two baselines, one 5 s episode) goes through SUMO in a subprocess
(libsumo holds one simulation per process).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from helpers import ROOT, ROUTES

from sumo_rl_drive import cli as cli_module
from sumo_rl_drive.cli import main
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.evaluation import results
from sumo_rl_drive.evaluation.metrics import METRIC_COLUMNS
from sumo_rl_drive.evaluation.results import results_table

RUN = "import sys; from sumo_rl_drive.cli import main; sys.exit(main(sys.argv[1:]))"
CHECKPOINT = ROOT / "agents" / "highway-a3c.pt"
HEADER = (
    "| scenario | policy | return | coll./1000 s | off-road | episode s | km/h | trav. lane "
    "| lane ch. | overtakes | gap at change m | jerk m/s³ | min headway s | min TTC s "
    "| held up veh·s |"
)
RULE = "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
MARGINS_ZERO = " 0.00 ± 0.00 | 0.0 ± 0.0 | 0 ± 0 |"  # the last three columns, metrics 0 ± 0


def cli(*args: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    """``sumo-rl-drive ARGS`` in a fresh process, temp files below ``tmp``."""
    env = {**os.environ, "TMPDIR": str(tmp), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", RUN, *args], capture_output=True, text=True,
                          env=env, timeout=300, check=False)  # fmt: skip


def write_summary(folder: Path, policy: str, **metrics: tuple[float | None, float | None]) -> None:
    """A one-row ``summary.csv`` as ``evaluate`` writes it; metrics not given are 0 ± 0,
    ``None`` an empty cell (a metric that never occurred)."""
    cells: list[object] = [policy, 10]
    for col in METRIC_COLUMNS:
        mean, std = metrics.get(col, (0.0, 0.0))
        cells += ["" if mean is None else mean, "" if std is None else std]
    names = ["policy", "episodes"] + [f"{c}_{s}" for c in METRIC_COLUMNS for s in ("mean", "std")]
    folder.mkdir(parents=True)
    (folder / "summary.csv").write_text(
        ",".join(names) + "\n" + ",".join(str(c) for c in cells) + "\n", encoding="utf-8"
    )


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    """Two scenarios; ``a3c-rl-only/`` holds an a3c evaluation under another name."""
    out = tmp_path / "results"
    write_summary(
        out / "highway" / "a3c",
        "a3c",
        **{
            "return": (1776.4, 27.25),
            "collisions_per_1000s": (0.0, 0.0),
            "offroad": (0.0, 0.0),
            "sim_time_s": (200.0, 0.0),
            "mean_speed_kmh": (108.625, 1.25),
            "traveling_lane_share": (0.0175, 0.0125),
            "lane_changes": (1.0, 0.0),
            "overtakes": (11.75, 1.5),
            "lane_change_gap_m": (41.125, 5.25),
            "mean_abs_jerk": (0.4, 0.03),
            "min_headway_s": (0.84, 0.1),
            "min_ttc_s": (None, None),
            "held_up_veh_s": (412.0, 30.5),
        },
    )
    write_summary(
        out / "highway" / "a3c-guard",
        "a3c+guard",
        **{"return": (1778.0, 28.0), "sim_time_s": (200.0, 0.0), "lane_change_gap_m": (41.2, 5.1)},
    )
    write_summary(
        out / "highway" / "keep-lane",
        "keep-lane",
        **{"return": (1551.0, 18.0), "lane_change_gap_m": (None, None)},
    )
    write_summary(
        out / "highway-sparse" / "sumo",
        "sumo",
        **{"return": (1730.2, 15.1), "collisions_per_1000s": (125.0, 375.0), "offroad": (0.9, 0.3)},
    )
    write_summary(out / "highway-sparse" / "a3c-rl-only", "a3c", **{"return": (1695.0, 72.0)})
    (out / "notes.md").write_text("not an evaluation\n", encoding="utf-8")
    return out


EXPECTED_TABLE = "\n".join(
    [
        HEADER,
        RULE,
        "| highway | a3c | 1776 ± 27 | 0.00 ± 0.00 | 0.0 ± 0.0 | 200.0 ± 0.0 | 108.6 ± 1.2 "
        "| 0.02 ± 0.01 | 1.0 ± 0.0 | 11.8 ± 1.5 | 41.1 ± 5.2 | 0.40 ± 0.03 | 0.84 ± 0.10 | – "
        "| 412 ± 30 |",
        "| highway | a3c+guard | 1778 ± 28 | 0.00 ± 0.00 | 0.0 ± 0.0 | 200.0 ± 0.0 | 0.0 ± 0.0 "
        "| 0.00 ± 0.00 | 0.0 ± 0.0 | 0.0 ± 0.0 | 41.2 ± 5.1 | 0.00 ± 0.00 |" + MARGINS_ZERO,
        "| highway | keep-lane | 1551 ± 18 | 0.00 ± 0.00 | 0.0 ± 0.0 | 0.0 ± 0.0 | 0.0 ± 0.0 "
        "| 0.00 ± 0.00 | 0.0 ± 0.0 | 0.0 ± 0.0 | – | 0.00 ± 0.00 |" + MARGINS_ZERO,
        "| highway-sparse | a3c (a3c-rl-only) | 1695 ± 72 | 0.00 ± 0.00 | 0.0 ± 0.0 "
        "| 0.0 ± 0.0 | 0.0 ± 0.0 | 0.00 ± 0.00 | 0.0 ± 0.0 | 0.0 ± 0.0 | 0.0 ± 0.0 "
        "| 0.00 ± 0.00 |" + MARGINS_ZERO,
        "| highway-sparse | sumo | 1730 ± 15 | 125.00 ± 375.00 | 0.9 ± 0.3 | 0.0 ± 0.0 "
        "| 0.0 ± 0.0 | 0.00 ± 0.00 | 0.0 ± 0.0 | 0.0 ± 0.0 | 0.0 ± 0.0 | 0.00 ± 0.00 |"
        + MARGINS_ZERO,
    ]
)


def test_table_of_hand_written_summaries(results_dir: Path) -> None:
    assert results_table(results_dir) == EXPECTED_TABLE


def test_summaries_from_before_the_safety_margins_show_dashes(tmp_path: Path) -> None:
    write_summary(tmp_path / "highway" / "sumo", "sumo", **{"return": (1694.0, 2.0)})
    summary = tmp_path / "highway" / "sumo" / "summary.csv"
    old = pd.read_csv(summary).drop(
        columns=[
            f"{c}_{s}"
            for c in ("min_headway_s", "min_ttc_s", "held_up_veh_s")
            for s in ("mean", "std")
        ]  # fmt: skip
    )
    old.to_csv(summary, index=False)
    assert results_table(tmp_path).splitlines()[2].endswith("| 0.00 ± 0.00 | – | – | – |")


def test_results_table_command_prints_the_table(
    results_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["results", "table", str(results_dir)]) == 0
    captured = capsys.readouterr()
    assert captured.out == EXPECTED_TABLE + "\n"
    assert captured.err == ""


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("sumo-rl-drive: error: ")
    assert captured.out == ""
    return lines[0]


def test_table_of_a_folder_without_summaries(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "highway").mkdir()
    (tmp_path / "highway" / "summary.csv").write_text("policy\nsumo\n", encoding="utf-8")  # depth 1
    assert main(["results", "table", str(tmp_path)]) == 2
    assert _error_line(capsys) == (
        f"sumo-rl-drive: error: {tmp_path}: no evaluation summaries (*/*/summary.csv)"
    )


def test_table_of_a_missing_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["results", "table", str(tmp_path / "nope")]) == 2
    assert "nope: no evaluation summaries" in _error_line(capsys)


def test_a_bad_scenario_stops_the_run_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    missing = tmp_path / "missing.yaml"
    rc = main(["results", "run", "--checkpoint", str(CHECKPOINT), "--out", str(out),
               "--scenario", str(ROUTES / "highway.yaml"), "--scenario", str(missing)])  # fmt: skip
    assert rc == 2
    assert "missing.yaml" in _error_line(capsys)
    assert not out.exists()


def test_two_scenarios_of_one_name_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "highway.yaml"
    other.write_text((ROUTES / "highway.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / "out"
    rc = main(["results", "run", "--checkpoint", str(CHECKPOINT), "--out", str(out),
               "--scenario", str(ROUTES / "highway.yaml"), "--scenario", str(other)])  # fmt: skip
    assert rc == 2
    assert "highway/" in _error_line(capsys)
    assert not out.exists()


def test_cli_defaults_are_the_tables() -> None:
    assert cli_module.RESULT_SCENARIOS == results.RESULT_SCENARIOS
    assert cli_module.cli_parser.RESULT_POLICIES == results.RESULT_POLICIES
    assert cli_module.DEFAULT_POLICIES == results.DEFAULT_POLICIES


@pytest.mark.sumo
def test_results_run_evaluates_into_the_table_layout(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = cli("results", "run", "--checkpoint", str(CHECKPOINT), "--out", str(out),
              "--scenario", str(ROUTES / "highway.yaml"), "--policy", "sumo",
              "--policy", "keep-lane", "--episodes", "1", "--length-s", "5",
              tmp=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr

    assert sorted(p.relative_to(out).as_posix() for p in out.glob("*/*")) == [
        "highway/keep-lane",
        "highway/sumo",
    ]
    for policy in ("keep-lane", "sumo"):
        folder = out / "highway" / policy
        for name in ("evaluation.csv", "summary.csv", "trajectory.csv", "evaluation.yaml"):
            assert (folder / name).is_file(), folder / name
        ev = pd.read_csv(folder / "evaluation.csv")
        assert ev["policy"].tolist() == [policy]
        assert ev["seed"].tolist() == [1000]  # the default --seed
        meta = yaml.safe_load((folder / "evaluation.yaml").read_text(encoding="utf-8"))
        assert meta["episodes"] == 1 and meta["episode_length_s"] == 5.0
        assert meta["checkpoint"] is None
    assert res.stderr.splitlines() == [
        f"highway sumo: wrote {out / 'highway' / 'sumo'}",
        f"highway keep-lane: wrote {out / 'highway' / 'keep-lane'}",
    ]

    lines = res.stdout.splitlines()
    assert lines[:2] == [HEADER, RULE]
    assert len(lines) == 4
    assert lines[2].startswith("| highway | keep-lane | ")
    assert lines[3].startswith("| highway | sumo | ")
    for line in lines[2:]:
        cells = line.split(" | ")
        assert len(cells) == 15
        assert cells[3] == "0.00 ± 0.00"  # no collision in 5 s
        assert cells[5] == "5.0 ± 0.0"  # the whole 5 s episode
    assert res.stdout == results_table(out) + "\n"


def test_grid_table_has_a_row_per_scenario_and_a_column_per_folder(tmp_path: Path) -> None:
    def evaluation(
        folder: Path, returns: list[float], collisions: list[int], off: list[int]
    ) -> None:
        folder.mkdir(parents=True)
        pd.DataFrame({"return": returns, "collisions": collisions, "offroad": off}).to_csv(
            folder / "evaluation.csv", index=False
        )

    evaluation(tmp_path / "v01" / "sumo", [100.0, 200.0], [0, 0], [0, 0])
    evaluation(tmp_path / "v01" / "a3c-new", [50.0, 20.0], [1, 0], [0, 1])
    evaluation(tmp_path / "v02" / "sumo", [10.0, 30.0], [2, 0], [0, 0])
    assert results.grid_table(tmp_path, ["a3c-new", "sumo"]) == "\n".join(
        [
            "| scenario | a3c-new | sumo |",
            "|---|---|---|",
            "| v01 | 35 (1/1) | 150 (0/0) |",
            "| v02 | – | 20 (1/0) |",
        ]
    )
    assert results.grid_table(tmp_path).splitlines()[0] == "| scenario | a3c-new | sumo |"
    with pytest.raises(ConfigError, match="no evaluations"):
        results.grid_table(tmp_path / "v01" / "sumo")


def test_lap_table_gives_each_folders_best_lap_and_its_ratio_to_the_baseline(
    tmp_path: Path,
) -> None:
    def evaluation(folder: Path, best: list[float], laps: list[int], off: list[int]) -> None:
        folder.mkdir(parents=True)
        pd.DataFrame({"best_lap_s": best, "laps": laps, "offroad": off}).to_csv(
            folder / "evaluation.csv", index=False
        )

    nan = float("nan")
    evaluation(tmp_path / "course-01" / "curve-speed", [90.0, 92.0], [3, 3], [0, 0])
    evaluation(tmp_path / "course-01" / "a3c", [99.0, nan], [2, 0], [0, 1])
    evaluation(tmp_path / "test-course" / "a3c", [nan], [0], [1])
    assert results.lap_table(tmp_path, ["a3c", "curve-speed"]) == "\n".join(
        [
            "| scenario | a3c | curve-speed | a3c / curve-speed |",
            "|---|---|---|---|",
            "| course-01 | 99.0 (2/1) | 90.0 (6/0) | 1.100 |",
            "| test-course | – (0/1) | – | – |",
        ]
    )
    assert results.lap_table(tmp_path).splitlines()[0] == (
        "| scenario | a3c | curve-speed | a3c / curve-speed |"
    )
    with pytest.raises(ConfigError, match="no evaluations"):
        results.lap_table(tmp_path / "course-01" / "a3c")
