"""Helpers of the hardening tests (tests/hardening/): the shared files, the one-line error
check, a toy training run; on ``sys.path`` with the other test helpers."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from helpers import ROOT, ROUTES, make_toy_env

from sumo_rl_drive import training
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.cli import main

CHECKPOINT = ROOT / "agents" / "highway-a3c.pt"
SCENARIO = ROUTES / "highway.yaml"
PAPER_AGENT = ROOT / "agents" / "a3c-paper.yaml"
NOWHERE = "/proc/nope/out"  # nothing can be created below /proc, not even by root
AGENT = AgentConfig(
    hidden_sizes=(32, 32),
    lr_actor=1e-3,
    lr_critic=1e-3,
    t_max=20,
    report_every=500,
    checkpoint_every=1000,
)


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run ``sumo-rl-drive ARGV``; it must fail with exit 2 and one line on stderr."""
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1 and err.endswith("\n"), err
    assert lines[0].startswith("sumo-rl-drive: error: ") and "Traceback" not in err
    return lines[0]


def file_tree(root: Path) -> dict[str, bytes | None]:
    """Every path below ``root`` with its bytes (``None`` for folders)."""
    return {
        str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(root.rglob("*"))
    }


def agent_file(tmp_path: Path) -> Path:
    path = tmp_path / "agent.yaml"
    path.write_text(yaml.safe_dump(AGENT.model_dump(mode="json")), encoding="utf-8")
    return path


def train_argv(out: Path | str, *extra: str) -> list[str]:
    """``train`` with the shipped scenario and agent files (paths that need no cwd)."""
    return ["train", "--scenario", str(SCENARIO), "--agent", str(PAPER_AGENT), "--out", str(out),
            *extra]  # fmt: skip


def toy_training(monkeypatch: pytest.MonkeyPatch) -> None:
    """``train`` on the scenario file, but with the toy env (no SUMO) in every worker."""
    monkeypatch.setattr(training, "HighwayEnvFactory", lambda *args, **kwargs: make_toy_env)
