"""Hardening: evaluate replaces its results only on success.

Every bad input is one line on stderr, exit code 2, nothing written or lost. The tests
run as root: an unwritable place is a path below ``/proc`` or a monkeypatched failure.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from hardening_helpers import CHECKPOINT, SCENARIO, file_tree, one_line_error
from helpers import ROOT

from sumo_rl_drive import output_files
from sumo_rl_drive.cli import main
from sumo_rl_drive.errors import SimulationError
from sumo_rl_drive.evaluation import evaluate as evaluate_module
from sumo_rl_drive.evaluation.metrics import METRIC_COLUMNS
from sumo_rl_drive.evaluation.results import results_table
from sumo_rl_drive.report.csv_log import CsvLog

# --- E: evaluate replaces its results only on success -------------------------------------


class _FakeEpisodes:
    """Stands in for the episode driver (no SUMO): one trajectory row per episode; episode
    ``fail_at`` raises (as a dying SUMO would) after writing its row."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.fail_at = fail_at

    def __call__(
        self, env: Any, act: Any, seed: int, episode: int, traj: CsvLog
    ) -> tuple[pd.DataFrame, pd.DataFrame]:
        traj.write({c: seed if c == "t" else episode for c in evaluate_module.TRAJECTORY_COLUMNS})
        if episode == self.fail_at:
            raise SimulationError(f"SUMO died in episode {episode}")
        return pd.DataFrame(), pd.DataFrame()


@pytest.fixture
def fake_episodes(monkeypatch: pytest.MonkeyPatch) -> _FakeEpisodes:
    fake = _FakeEpisodes()
    monkeypatch.setattr(evaluate_module, "_run_episode", fake)
    monkeypatch.setattr(
        evaluate_module, "episode_metrics", lambda *a: {c: 1.0 for c in METRIC_COLUMNS}
    )
    return fake


def _evaluate(out: Path, seed: int = 1000) -> list[str]:
    return ["evaluate", "--policy", "keep-lane", "--scenario", str(SCENARIO), "--episodes", "2",
            "--seed", str(seed), "--out", str(out)]  # fmt: skip


def test_a_failed_evaluate_leaves_the_previous_results(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    capsys.readouterr()
    (out / output_files.PASSING_TRACK_PNG).write_bytes(b"the old report's plot")
    before = file_tree(tmp_path)
    assert sorted(before) == ["eval", *(f"eval/{n}" for n in sorted(
        [*output_files.EVALUATION_OUTPUTS[:3], output_files.EVALUATION_META,
         output_files.PASSING_TRACK_PNG]))]  # fmt: skip
    fake_episodes.fail_at = 1
    line = one_line_error(capsys, _evaluate(out, seed=2000))
    assert line == "sumo-rl-drive: error: SUMO died in episode 1"
    assert file_tree(tmp_path) == before  # nothing lost, no half results, no temporary folder


def test_a_successful_evaluate_replaces_all_the_previous_files(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    (out / output_files.PASSING_TRACK_PNG).write_bytes(b"the old report's plot")
    (out / "notes.txt").write_text("mine\n", encoding="utf-8")
    assert main(_evaluate(out, seed=2000)) == 0
    capsys.readouterr()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eval"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["evaluation.csv", "evaluation.yaml", "notes.txt", "summary.csv", "trajectory.csv"]
    )  # the old plot went with the old results; other files stay
    assert pd.read_csv(out / "evaluation.csv")["seed"].tolist() == [2000, 2001]
    assert yaml.safe_load((out / "evaluation.yaml").read_text(encoding="utf-8"))["seed"] == 2000


def test_a_failed_evaluate_into_a_new_folder_creates_nothing(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_episodes.fail_at = 0
    one_line_error(capsys, _evaluate(tmp_path / "new" / "eval"))
    assert list(tmp_path.iterdir()) == []
    fake_episodes.fail_at = None
    assert main(_evaluate(tmp_path / "new" / "eval")) == 0
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))[:2] == [
        "new",
        "new/eval",
    ]
    assert (tmp_path / "new" / "eval" / "summary.csv").is_file()


def test_a_full_disk_during_evaluate_is_one_line(
    tmp_path: Path,
    fake_episodes: _FakeEpisodes,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    capsys.readouterr()
    before = file_tree(tmp_path)
    real_write = CsvLog.write

    def write(self: CsvLog, row: Any) -> None:
        if self.path.name == output_files.TRAJECTORY:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(self, row)

    monkeypatch.setattr(CsvLog, "write", write)
    line = one_line_error(capsys, _evaluate(out, seed=2000))
    assert "evaluation not written (No space left on device); the folder is as it was" in line
    assert file_tree(tmp_path) == before


def test_the_results_table_skips_temporary_folders(tmp_path: Path) -> None:
    header = ["policy", "episodes"] + [f"{c}_{s}" for c in METRIC_COLUMNS for s in ("mean", "std")]
    for folder in ("sumo", ".sumo.evaluate-123-abcd"):  # the second: a killed evaluate's
        (tmp_path / "highway" / folder).mkdir(parents=True)
        row = ["sumo", "1"] + ["1.0"] * (len(header) - 2)
        (tmp_path / "highway" / folder / "summary.csv").write_text(
            ",".join(header) + "\n" + ",".join(row) + "\n", encoding="utf-8"
        )
    assert len(results_table(tmp_path).splitlines()) == 3


@pytest.mark.sumo
def test_evaluate_writes_the_same_bytes_into_a_new_and_an_old_folder(tmp_path: Path) -> None:
    """The shipped policy, 1 episode of 10 s: the files are the same whether the folder is
    new or holds an older evaluation (which they replace)."""
    raw = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    raw["network"]["file"] = str(ROOT / "networks" / "ring-r200-lefthand.net.xml")
    raw["episode"]["length_s"] = 10.0
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(raw), encoding="utf-8")
    run = "import sys; from sumo_rl_drive.cli import main; sys.exit(main(sys.argv[1:]))"

    def evaluate(out: Path, seed: int) -> None:
        args = [
            "evaluate",
            "--policy",
            "a3c",
            "--checkpoint",
            str(CHECKPOINT),
            "--scenario",
            str(scenario),
            "--episodes",
            "1",
            "--seed",
            str(seed),
            "--out",
            str(out),
        ]
        env = {**os.environ, "TMPDIR": str(tmp_path), "OMP_NUM_THREADS": "1"}
        res = subprocess.run([sys.executable, "-c", run, *args], capture_output=True, text=True,
                             env=env, timeout=300, check=False)  # fmt: skip
        assert res.returncode == 0, res.stderr

    evaluate(tmp_path / "new", 1000)
    evaluate(tmp_path / "old", 1001)
    evaluate(tmp_path / "old", 1000)
    assert file_tree(tmp_path / "old") == file_tree(tmp_path / "new")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
