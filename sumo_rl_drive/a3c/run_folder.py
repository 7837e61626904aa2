"""The run folder of a training run: start fresh, resume, or start from another checkpoint.

Before the workers start, the trainer checks the folder (writable; a fresh run refuses one
that holds a run, a resume one without a checkpoint), locks it for the whole run (a second
trainer on the same folder stops at once), reads and checks the checkpoint to resume or to
start from, cuts the CSVs back to the resumed checkpoint's step, and writes
``config.yaml``. File names: :mod:`sumo_rl_drive.output_files`.
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import os
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.checkpoint import Checkpoint, Progress, read_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS
from sumo_rl_drive.a3c.periodic_eval import EVALUATION_COLUMNS
from sumo_rl_drive.a3c.run_stats import LEARNER_COLUMNS, PROGRESS_COLUMNS
from sumo_rl_drive.a3c.train_config import TrainConfig
from sumo_rl_drive.errors import CheckpointError, ConfigError
from sumo_rl_drive.provenance import versions
from sumo_rl_drive.report.csv_log import last_value, repair_csv


def check_run_folder(out: Path, resume: bool, what: str, create: bool = False) -> Path:
    """``out`` as a run folder to write into (see
    :func:`~sumo_rl_drive.output_files.check_output_dir`; ``create`` makes a missing one);
    with ``resume`` it must hold a checkpoint, and a missing folder is not created.

    Raises:
        CheckpointError: ``resume`` and no checkpoint in ``out``.
        ConfigError: ``out`` is not a folder, or cannot be created or written into.
    """
    if resume and not (out / output_files.CHECKPOINT).is_file():
        raise CheckpointError(f"{out}: no run to resume (no {output_files.CHECKPOINT})")
    return output_files.check_output_dir(out, what, create=create)


@contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold the run folder's lock (``flock`` on ``out/.lock``, which holds this pid) for the
    block; the lock file is removed on the way out, also on errors and Ctrl-C.

    Raises:
        ConfigError: another process holds the lock (its pid in the message, if known).
    """
    path = out / output_files.LOCK
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigError(
                f"{out}: cannot create the lock file {output_files.LOCK} "
                f"({output_files.os_reason(exc)})"
            ) from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _read_pid(fd)
            os.close(fd)
            raise ConfigError(
                f"{out}: another training run is using this folder"
                + (f" (pid {pid})" if pid else "")
            ) from None
        except BaseException:
            os.close(fd)
            raise
        # the lock is ours only if the file is still the one at ``path``: the previous
        # holder removes it on the way out, possibly between our open and our flock
        try:
            current = os.stat(path)
        except FileNotFoundError:
            current = None
        mine = os.fstat(fd)
        if current is not None and (current.st_dev, current.st_ino) == (mine.st_dev, mine.st_ino):
            break
        os.close(fd)
    try:
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError:  # e.g. a full disk: the lock holds without its pid
            pass
        yield
    finally:
        try:
            path.unlink(missing_ok=True)  # while still holding it (see above)
        except OSError:
            pass
        finally:
            os.close(fd)


def _read_pid(fd: int) -> int | None:
    """The pid recorded in a lock file (``None`` if none yet or unreadable)."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def checkpoint_to_resume(config: TrainConfig, obs_size: int, action_size: int) -> Checkpoint | None:
    """The run's own checkpoint with ``resume``; else check that the folder holds no run."""
    out = config.out_dir
    out.mkdir(parents=True, exist_ok=True)
    path = out / output_files.CHECKPOINT
    if not config.resume:
        existing = [name for name in output_files.RUN_OUTPUTS if (out / name).exists()]
        if existing:
            raise ConfigError(
                f"{out}: already holds a run ({', '.join(existing)}); "
                "pass --resume to continue it, or choose a new --out"
            )
        return None
    return checked_checkpoint(path, config.agent, obs_size, action_size)


def checked_checkpoint(
    path: Path, agent: AgentConfig, obs_size: int, action_size: int
) -> Checkpoint:
    """The checkpoint at ``path`` if its networks fit the env and the agent config."""
    ckpt = read_checkpoint(path)
    if (ckpt.obs_size, ckpt.action_size) != (obs_size, action_size):
        raise CheckpointError(
            f"{path}: made for obs/action sizes {ckpt.obs_size}/"
            f"{ckpt.action_size}, the env has {obs_size}/{action_size}"
        )
    if ckpt.agent.hidden_sizes != agent.hidden_sizes:
        raise CheckpointError(
            f"{path}: hidden sizes {list(ckpt.agent.hidden_sizes)}, the agent "
            f"config has {list(agent.hidden_sizes)}"
        )
    old, new = ckpt.agent.model_dump(), agent.model_dump()
    changed = [k for k in new if old.get(k) != new[k]]
    if changed:
        print(f"a3c: starting from {path} with changed agent fields {changed}", file=sys.stderr)
    return ckpt


def init_record(path: Path, ckpt: Checkpoint) -> dict[str, Any]:
    """What ``config.yaml`` records of the checkpoint a fine-tune starts from."""
    return {
        "file": str(path.resolve()),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "global_step": ckpt.progress.global_step,
    }


def previous_init_record(out: Path) -> Any:
    """The ``init_from`` record of the run being resumed (None if it started fresh)."""
    try:
        doc = yaml.safe_load((out / output_files.CONFIG).read_text(encoding="utf-8"))
        return doc["train"]["init_from"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def repair_reports(out: Path, progress: Progress) -> Progress:
    """Cut the CSVs back to the checkpoint's global step (and drop a ``best.pt`` from an
    evaluation past it, whose row goes too); continue the episode numbering."""
    _drop_later_best(out / output_files.BEST, progress.global_step)
    try:
        repair_csv(out / output_files.EPISODES, EPISODE_COLUMNS, progress.global_step)
        repair_csv(out / output_files.PROGRESS, PROGRESS_COLUMNS, progress.global_step)
        repair_csv(out / output_files.LEARNER, LEARNER_COLUMNS, progress.global_step)
        repair_csv(out / output_files.EVALUATIONS, EVALUATION_COLUMNS, progress.global_step)
    except ValueError as exc:
        raise CheckpointError(f"cannot resume: {exc}") from exc
    last = last_value(out / output_files.EPISODES, "episode")
    episodes = max(progress.episodes, int(last) if last else 0)
    return dataclasses.replace(progress, episodes=episodes)


def _drop_later_best(path: Path, step: int) -> None:
    """Remove ``best.pt`` if it is from after ``step`` (or unreadable)."""
    if not path.is_file():
        return
    try:
        later = read_checkpoint(path).progress.global_step > step
    except CheckpointError:
        later = True
    if later:
        path.unlink()
        print(f"a3c: removed {path}: its evaluation came after the checkpoint", file=sys.stderr)


def write_run_config(
    config: TrainConfig,
    obs_size: int,
    action_size: int,
    start_step: int,
    init_record: Mapping[str, Any] | None,
) -> None:
    """``config.yaml``: the caller's resolved config plus agent, run settings and versions."""
    factory = config.env_factory
    func = getattr(factory, "func", factory)  # functools.partial -> the wrapped function
    doc = {
        **_plain(dict(config.resolved_config)),
        "agent": config.agent.model_dump(mode="json"),
        "train": {
            "steps": config.steps,
            "workers": config.workers,
            "seed": config.seed,
            "resume": config.resume,
            "resumed_from_step": start_step,
            "init_from": init_record,  # file, sha256 and global step of the weights started from
            "start_method": config.start_method,
            "out_dir": str(config.out_dir),
        },
        "env": {
            "factory": f"{getattr(func, '__module__', '?')}."
            f"{getattr(func, '__qualname__', type(func).__name__)}",
            "obs_size": obs_size,
            "action_size": action_size,
        },
        "versions": versions(),
    }
    path = config.out_dir / output_files.CONFIG
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(yaml.safe_dump(_plain(doc), sort_keys=False), encoding="utf-8")
    tmp.replace(path)


def _plain(obj: Any) -> Any:
    """``obj`` with containers as dicts/lists and leaves YAML can represent (else ``str``)."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, bool | float) or type(obj) is int:
        return obj
    return str(obj)  # also turns str subclasses such as torch's version into str
