"""Hardening: every output place is checked before the work starts.

Every bad input is one line on stderr, exit code 2, nothing written or lost. The tests
run as root: an unwritable place is a path below ``/proc`` or a monkeypatched failure.
"""

from __future__ import annotations

import errno
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hardening_helpers import CHECKPOINT, NOWHERE, SCENARIO, file_tree, one_line_error, train_argv

from sumo_rl_drive import output_files

# --- C: outputs checked before the work ----------------------------------------------------


def _commands(out: str) -> dict[str, list[str]]:
    """Each command writing a folder, its output at ``out``."""
    return {
        "train": train_argv(out),
        "evaluate": [
            "evaluate",
            "--policy",
            "keep-lane",
            "--scenario",
            str(SCENARIO),
            "--out",
            out,
        ],
        "results run": [
            "results",
            "run",
            "--checkpoint",
            str(CHECKPOINT),
            "--scenario",
            str(SCENARIO),
            "--out",
            out,
        ],  # fmt: skip
        "scenario build": ["scenario", "build", str(SCENARIO), "--out", out],
        "network build": ["network", "build", "--out", out],
    }


def _file_commands(out: str) -> dict[str, list[str]]:
    """Each command writing a file, its output at ``out``."""
    return {
        "reward plot": ["reward", "plot", "--out", out],
        "distil": ["distil", "--checkpoint", str(CHECKPOINT), "--out", out],
    }


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_file_where_a_folder_goes(
    a_file: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    before = file_tree(a_file.parent)
    line = one_line_error(capsys, _commands(str(a_file))[name])
    assert line == f"sumo-rl-drive: error: --out: {a_file} is a file, not a folder"
    assert file_tree(a_file.parent) == before


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_folder_below_a_file(a_file: Path, capsys: pytest.CaptureFixture[str], name: str) -> None:
    before = file_tree(a_file.parent)
    line = one_line_error(capsys, _commands(str(a_file / "sub"))[name])
    assert f"--out: cannot create {a_file / 'sub'}: {a_file} is a file, not a folder" in line
    assert file_tree(a_file.parent) == before


@pytest.mark.parametrize("name", list(_file_commands("x")))
def test_a_folder_where_a_file_goes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    folder = tmp_path / "out.png"
    folder.mkdir()
    line = one_line_error(capsys, _file_commands(str(folder))[name])
    assert line == f"sumo-rl-drive: error: --out: {folder} is a folder, not a file"
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("name", [*_commands("x"), *_file_commands("x")])
def test_a_place_nothing_can_be_created_in(capsys: pytest.CaptureFixture[str], name: str) -> None:
    out = NOWHERE + ("/x.pt" if name in _file_commands("x") else "")
    line = one_line_error(capsys, {**_commands(out), **_file_commands(out)}[name])
    assert line.startswith("sumo-rl-drive: error: --out: cannot create /proc/nope")


def _read_only(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """Files cannot be created in ``folder`` (as on a read-only file system): root ignores
    permissions, so the probe's ``mkstemp`` is made to fail there."""
    real = tempfile.mkstemp

    def mkstemp(*args: Any, **kwargs: Any) -> Any:
        if Path(kwargs.get("dir") or "").resolve() == folder.resolve():
            raise OSError(errno.EROFS, "Read-only file system")
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    out = tmp_path / "ro"
    out.mkdir()
    _read_only(monkeypatch, out)
    line = one_line_error(capsys, _commands(str(out))[name])
    assert line == f"sumo-rl-drive: error: --out: cannot write into {out} (Read-only file system)"
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("name", list(_file_commands("x")))
def test_a_file_in_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    _read_only(monkeypatch, tmp_path)
    line = one_line_error(capsys, _file_commands(str(tmp_path / "x.pt"))[name])
    assert (
        line == f"sumo-rl-drive: error: --out: cannot write into {tmp_path} (Read-only file system)"
    )
    assert list(tmp_path.iterdir()) == []


def test_report_of_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "episodes.csv").write_text("episode\n", encoding="utf-8")
    _read_only(monkeypatch, tmp_path)
    line = one_line_error(capsys, ["report", str(tmp_path)])
    assert (
        line
        == f"sumo-rl-drive: error: report: cannot write into {tmp_path} (Read-only file system)"
    )


def test_the_probes_leave_nothing_behind(tmp_path: Path) -> None:
    assert output_files.check_output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert (tmp_path / "a" / "b").is_dir() and list((tmp_path / "a" / "b").iterdir()) == []
    assert output_files.check_output_dir(tmp_path / "c", "--out", create=False) == tmp_path / "c"
    assert output_files.check_output_file(tmp_path / "d" / "e.png", "--out")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b"]


def test_distil_checks_its_rounds_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "x.csv").mkdir()
    line = one_line_error(
        capsys, ["distil", "--checkpoint", str(CHECKPOINT), "--out", str(tmp_path / "x.pt")]
    )
    assert line == f"sumo-rl-drive: error: --out: {tmp_path / 'x.csv'} is a folder, not a file"
    line = one_line_error(
        capsys, ["distil", "--checkpoint", str(CHECKPOINT), "--out", str(tmp_path / "y.csv")]
    )
    assert "its rounds go to" in line and "would overwrite it" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]
