"""The run folder of a training run: start fresh, resume, or start from another checkpoint.

Before the workers start, the trainer checks the folder (a fresh run refuses one that
holds a run), reads and checks the checkpoint to resume or to start from, cuts the CSVs
back to the resumed checkpoint's step, and writes ``config.yaml``. File names:
:mod:`sumo_rl_drive.output_files`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.checkpoint import Checkpoint, Progress, read_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS
from sumo_rl_drive.a3c.run_stats import PROGRESS_COLUMNS
from sumo_rl_drive.a3c.train_config import TrainConfig
from sumo_rl_drive.errors import CheckpointError, ConfigError
from sumo_rl_drive.provenance import versions
from sumo_rl_drive.report.csv_log import last_value, repair_csv


def checkpoint_to_resume(config: TrainConfig, obs_size: int, action_size: int) -> Checkpoint | None:
    """The run's own checkpoint with ``resume``; else check that the folder holds no run."""
    out = config.out_dir
    out.mkdir(parents=True, exist_ok=True)
    path = out / output_files.CHECKPOINT
    if not config.resume:
        names = (output_files.CHECKPOINT, output_files.EPISODES, output_files.PROGRESS)
        existing = [name for name in names if (out / name).exists()]
        if existing:
            raise ConfigError(
                f"{out}: already holds a run ({', '.join(existing)}); "
                "pass resume=True or choose a new out_dir"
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
    """Cut both CSVs back to the checkpoint's global step; continue the episode numbering."""
    try:
        repair_csv(out / output_files.EPISODES, EPISODE_COLUMNS, progress.global_step)
        repair_csv(out / output_files.PROGRESS, PROGRESS_COLUMNS, progress.global_step)
    except ValueError as exc:
        raise CheckpointError(f"cannot resume: {exc}") from exc
    last = last_value(out / output_files.EPISODES, "episode")
    episodes = max(progress.episodes, int(last) if last else 0)
    return dataclasses.replace(progress, episodes=episodes)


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
