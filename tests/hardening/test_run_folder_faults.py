"""Hardening: one trainer per run folder; a write that fails mid-run.

Every bad input is one line on stderr, exit code 2, nothing written or lost. The tests
run as root: an unwritable place is a path below ``/proc`` or a monkeypatched failure.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from hardening_helpers import (
    AGENT,
    SCENARIO,
    agent_file,
    file_tree,
    one_line_error,
    toy_training,
)
from helpers import ROOT, make_toy_env, shared_models

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c import run_folder, trainer
from sumo_rl_drive.a3c.checkpoint import Progress, read_checkpoint, save_checkpoint
from sumo_rl_drive.a3c.trainer import TrainConfig, train
from sumo_rl_drive.errors import ConfigError, TrainingError
from sumo_rl_drive.report.csv_log import CsvLog

# --- F: one trainer per run folder ---------------------------------------------------------

HOLD = """
import sys, time
from pathlib import Path
from sumo_rl_drive.a3c.run_folder import locked
with locked(Path(sys.argv[1])):
    print("locked", flush=True)
    time.sleep(120)
"""


def test_a_second_trainer_on_a_locked_folder_stops_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "locked\n"
        toy_training(monkeypatch)
        argv = ["train", "--scenario", str(SCENARIO), "--agent", str(agent_file(tmp_path)),
                "--workers", "1", "--steps", "100", "--out", str(out), "--no-progress"]  # fmt: skip
        line = one_line_error(capsys, argv)
        assert line == (
            f"sumo-rl-drive: error: {out}: another training run is using this folder "
            f"(pid {holder.pid})"
        )
        assert sorted(p.name for p in out.iterdir()) == [output_files.LOCK]  # the holder's
        with pytest.raises(ConfigError, match=f"another training run.*pid {holder.pid}"):
            with run_folder.locked(out):
                pass
    finally:
        holder.kill()
        holder.wait()
    with run_folder.locked(out):  # a dead holder's lock is free, its stale file no matter
        assert (out / output_files.LOCK).read_text() == f"{os.getpid()}\n"
    assert list(out.iterdir()) == []  # released and removed


def test_the_lock_is_released_on_errors(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with run_folder.locked(tmp_path):
            raise RuntimeError("boom")
    with pytest.raises(KeyboardInterrupt):
        with run_folder.locked(tmp_path):
            raise KeyboardInterrupt
    with run_folder.locked(tmp_path):
        pass
    assert list(tmp_path.iterdir()) == []


TRAIN_UNTIL_INTERRUPTED = """
import signal, sys
from pathlib import Path
# Ctrl-C as in a terminal, whatever the test process left its children to inherit
signal.signal(signal.SIGINT, signal.default_int_handler)
from helpers import make_toy_env
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.trainer import TrainConfig, train
agent = AgentConfig(hidden_sizes=(32, 32), report_every=500, checkpoint_every=1000)
try:
    train(TrainConfig(env_factory=make_toy_env, agent=agent, out_dir=Path(sys.argv[1]),
                      steps=10**9, workers=1))
except KeyboardInterrupt:
    sys.exit(130)
"""


def log_text(tmp_path: Path) -> str:
    """The first trainer's stderr (its last 2,000 characters)."""
    return (tmp_path / "first.log").read_text()[-2000:]


@pytest.mark.slow
def test_two_trainers_on_one_fresh_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), *sys.path])}
    log = open(tmp_path / "first.log", "w")  # noqa: SIM115 (closed below)
    first = subprocess.Popen(
        [sys.executable, "-c", TRAIN_UNTIL_INTERRUPTED, str(out)], env=env, stderr=log
    )
    try:
        deadline = time.monotonic() + 120
        episodes = out / output_files.EPISODES
        while not episodes.exists() or len(episodes.read_text().splitlines()) < 3:
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline
            time.sleep(0.1)
        with pytest.raises(ConfigError) as info:
            train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, steps=100))
        assert (
            str(info.value) == f"{out}: another training run is using this folder (pid {first.pid})"
        )
        first.send_signal(signal.SIGINT)  # Ctrl-C: saves, then releases the lock
        try:
            code = first.wait(timeout=120)
        except subprocess.TimeoutExpired:  # say what the trainer was doing
            status = Path(f"/proc/{first.pid}/status")
            masks = [x for x in status.read_text().splitlines() if x.startswith("Sig")]
            pytest.fail(f"no exit 120 s after SIGINT; {masks}; log: {log_text(tmp_path)}")
        assert code == 130
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
        log.close()
    assert not (out / output_files.LOCK).exists()
    ckpt = read_checkpoint(out / output_files.CHECKPOINT)
    rows = pd.read_csv(out / output_files.EPISODES)
    assert set(rows["worker"]) == {0} and rows["global_step"].is_monotonic_increasing
    assert ckpt.progress.episodes == len(rows)  # the second wrote nothing in between


TRAIN_IN_THE_BACKGROUND = """
import signal, sys
from pathlib import Path
signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a shell starts `nohup ... &`
from helpers import make_toy_env
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.trainer import TrainConfig, train
from sumo_rl_drive.cli import _stoppable
agent = AgentConfig(hidden_sizes=(32, 32), report_every=500, checkpoint_every=10**9)
try:
    with _stoppable():  # what `sumo-rl-drive train` runs in
        train(TrainConfig(env_factory=make_toy_env, agent=agent, out_dir=Path(sys.argv[1]),
                          steps=10**9, workers=1, backend=sys.argv[2]))
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "backend"),
    [(signal.SIGTERM, "mp"), (signal.SIGINT, "mp"), (signal.SIGTERM, "ray")],
)
def test_a_background_run_stops_on_kill_and_saves(tmp_path: Path, sig: int, backend: str) -> None:
    if backend == "ray":  # ray.init sets SIGTERM's handler: the trainer's must stay
        pytest.importorskip(
            "ray", reason="the Ray extra is not installed (pip install -e '.[ray]')"
        )
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), *sys.path])}
    with open(tmp_path / "run.log", "w") as log:
        proc = subprocess.Popen(
            [sys.executable, "-c", TRAIN_IN_THE_BACKGROUND, str(out), backend], env=env, stderr=log
        )
        try:
            deadline = time.monotonic() + 300  # torch, a local Ray, the first chunk
            episodes = out / output_files.EPISODES
            while not episodes.exists() or len(episodes.read_text().splitlines()) < 3:
                assert proc.poll() is None, (tmp_path / "run.log").read_text()
                assert time.monotonic() < deadline
                time.sleep(0.1)
            proc.send_signal(sig)  # `kill PID` (or `kill -INT PID`) on a background run
            assert proc.wait(timeout=120) == 130, (tmp_path / "run.log").read_text()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    # no periodic checkpoint was due: this one is the stop's
    ckpt = read_checkpoint(out / output_files.CHECKPOINT)
    assert ckpt.progress.episodes == len(pd.read_csv(out / output_files.EPISODES))
    assert not (out / output_files.LOCK).exists()


# --- D: a write that fails mid-run ---------------------------------------------------------


def _failing_episode_rows(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """``episodes.csv`` rows fail with a full disk once a periodic checkpoint is on disk;
    returns the steps of the checkpoints saved."""
    saved: list[int] = []
    real_save, real_write = trainer.save_checkpoint, CsvLog.write

    def save(*args: Any, progress: Any, **kwargs: Any) -> None:
        real_save(*args, progress=progress, **kwargs)
        saved.append(progress.global_step)

    def write(self: CsvLog, row: Any) -> None:
        if self.path.name == output_files.EPISODES and any(s > 0 for s in saved):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(self, row)

    monkeypatch.setattr(trainer, "save_checkpoint", save)
    monkeypatch.setattr(CsvLog, "write", write)
    return saved


@pytest.mark.slow
def test_a_full_disk_stops_training_with_the_step_to_resume_from(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    saved = _failing_episode_rows(monkeypatch)
    with pytest.raises(TrainingError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10**6))
    message = str(info.value)
    step = read_checkpoint(tmp_path / output_files.CHECKPOINT).progress.global_step
    assert step == saved[-1] >= AGENT.checkpoint_every
    assert message == (
        f"{tmp_path / output_files.EPISODES}: cannot write (No space left on device); "
        f"training stopped, --resume will start from step {step}"
    )
    assert not (tmp_path / output_files.LOCK).exists()
    rows = pd.read_csv(tmp_path / output_files.EPISODES)
    assert len(rows) >= 1 and rows["global_step"].max() <= step  # as the checkpoint
    monkeypatch.undo()
    summary = train(
        TrainConfig(
            env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=step + 500, resume=True
        )
    )
    assert summary.global_step == step + 500 and summary.session_steps == 500
    rows = pd.read_csv(tmp_path / output_files.EPISODES)
    assert rows["episode"].tolist() == list(range(1, len(rows) + 1))  # nothing lost


@pytest.mark.slow
def test_a_full_disk_in_train_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    toy_training(monkeypatch)
    saved = _failing_episode_rows(monkeypatch)
    out = tmp_path / "run"
    argv = ["train", "--scenario", str(SCENARIO), "--agent", str(agent_file(tmp_path)),
            "--workers", "1", "--steps", "1000000", "--out", str(out), "--no-progress"]  # fmt: skip
    line = one_line_error(capsys, argv)
    assert line.endswith(f"--resume will start from step {saved[-1]}")
    assert "No space left on device" in line


def test_a_checkpoint_that_cannot_be_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first checkpoint (step 0, before any worker starts) fails: nothing to resume."""

    def save(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(trainer, "save_checkpoint", save)
    with pytest.raises(TrainingError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=100))
    assert str(info.value) == (
        f"{tmp_path / output_files.CHECKPOINT}: cannot write (Read-only file system); "
        "training stopped, no checkpoint was saved, so there is nothing to --resume"
    )
    assert not (tmp_path / output_files.LOCK).exists()


def test_a_config_yaml_that_cannot_be_written_on_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    agent = AGENT.model_copy(update={"hidden_sizes": (8,)})
    progress = Progress(global_step=10)
    save_checkpoint(tmp_path / output_files.CHECKPOINT, shared_models(agent, 3, 2), agent, 3, 2,
                    progress=progress, seed=0, worker_launches=(1,))  # fmt: skip
    before = file_tree(tmp_path)

    def write_config(*args: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(run_folder, "write_run_config", write_config)
    with pytest.raises(TrainingError, match="--resume will start from step 10$"):
        train(
            TrainConfig(
                env_factory=make_toy_env, agent=agent, out_dir=tmp_path, steps=20, resume=True
            )
        )
    assert file_tree(tmp_path) == before
