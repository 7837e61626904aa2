"""Hardening: messages that say what to do, and nothing more.

Every bad input is one line on stderr, exit code 2, nothing written or lost. The tests
run as root: an unwritable place is a path below ``/proc`` or a monkeypatched failure.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hardening_helpers import (
    AGENT,
    CHECKPOINT,
    SCENARIO,
    agent_file,
    one_line_error,
    toy_training,
    train_argv,
)
from helpers import make_toy_env

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.trainer import TrainConfig, train
from sumo_rl_drive.cli import main
from sumo_rl_drive.errors import CheckpointError, ConfigError

# --- G: messages ---------------------------------------------------------------------------


def test_a_folder_with_a_run_says_resume(tmp_path: Path) -> None:
    (tmp_path / output_files.EPISODES).write_text("x\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10))
    assert str(info.value) == (
        f"{tmp_path}: already holds a run (episodes.csv); pass --resume to continue it, "
        "or choose a new --out"
    )


def test_resume_into_a_missing_folder_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "missing"
    line = one_line_error(capsys, train_argv(out, "--resume"))
    assert line == f"sumo-rl-drive: error: {out}: no run to resume (no checkpoint.pt)"
    assert not out.exists()
    with pytest.raises(CheckpointError, match="no run to resume"):
        train(
            TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, steps=10, resume=True)
        )
    assert not out.exists()


class _NotTensors:
    """Pickled into a "checkpoint" that ``weights_only`` loading refuses."""


def _evaluate_argv(checkpoint: Path, tmp_path: Path) -> list[str]:
    """``evaluate`` of ``checkpoint`` on the shipped scenario into ``tmp_path/eval``."""
    return ["evaluate", "--policy", "a3c", "--checkpoint", str(checkpoint),
            "--scenario", str(SCENARIO), "--out", str(tmp_path / "eval")]  # fmt: skip


def test_a_checkpoint_of_other_objects_gives_no_unsafe_advice(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "objects.pt"
    torch.save({"actor": _NotTensors()}, path)
    line = one_line_error(capsys, _evaluate_argv(path, tmp_path))
    assert line.startswith(f"sumo-rl-drive: error: {path}: ")
    assert "not plain tensors: Unsupported global" in line and "_NotTensors" in line
    for advice in ("weights_only", "Re-running", "trusted", "\x1b["):
        assert advice not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["objects.pt"]


def test_a_truncated_checkpoint_is_one_short_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "half.pt"
    data = CHECKPOINT.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    line = one_line_error(capsys, _evaluate_argv(path, tmp_path))
    assert line.startswith(f"sumo-rl-drive: error: {path}: ")
    assert line.endswith(
        "(PytorchStreamReader failed reading zip archive: failed finding central directory)"
    )


@pytest.mark.slow
def test_no_progress_prints_the_summary_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    toy_training(monkeypatch)
    out = tmp_path / "run"
    argv = ["train", "--scenario", str(SCENARIO), "--agent", str(agent_file(tmp_path)),
            "--workers", "1", "--steps", "1000", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("a3c: 1000 global steps (1000 this session, ")
    assert lines[0].endswith(f"worker restarts; checkpoint {out / output_files.CHECKPOINT}")
    assert "TrainSummary(" not in lines[0]
    assert not (out / output_files.LOCK).exists()
