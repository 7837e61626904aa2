"""The names of every file the package writes into a run or evaluation folder.

One home, so that the writer (trainer, evaluation, plots) and every reader (``--resume``,
``report``, the tests) spell a name the same way. See docs/design.md for what each holds.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from sumo_rl_drive.errors import ConfigError

# a training run folder (``train --out DIR``)
CONFIG = "config.yaml"  # the resolved scenario, reward, agent, run settings and versions
CHECKPOINT = "checkpoint.pt"  # weights, optimizer statistics, counters (a3c/checkpoint.py)
EPISODES = "episodes.csv"  # one row per finished episode
PROGRESS = "progress.csv"  # one row per report window
LEARNER = "learner.csv"  # one row per report window: losses, entropy, values, grad norms
WORKERS = "workers.csv"  # one row per worker launch: node, pid, wall times, how it ended
EVALUATIONS = "evaluations.csv"  # `train --eval-every`: one row per evaluation and scenario
TENSORBOARD = "tensorboard"  # `train --tensorboard`: the event stream (a folder)
BEST = "best.pt"  # the snapshot of the best evaluation so far (a3c/periodic_eval.py)
LOCK = ".lock"  # held (flock) by the trainer using the folder; holds its pid; removed on exit
RETURN_PNG = "return.png"  # `report DIR`: episode return over the global step
COLLISIONS_PNG = "collisions.png"  # `report DIR`: collisions per 1000 s simulated
LEARNER_PNG = "learner.png"  # `report DIR`: the learner's curves from learner.csv

RUN_OUTPUTS = (
    CHECKPOINT, EPISODES, PROGRESS, LEARNER, WORKERS, EVALUATIONS, BEST, TENSORBOARD,
)  # fmt: skip
"""What marks a folder as holding a run: a fresh run refuses it (``--resume`` continues it)."""

# an evaluation folder (``evaluate --out DIR``)
EVALUATION = "evaluation.csv"  # one row per episode: the behaviour metrics
SUMMARY = "summary.csv"  # mean and std of each metric per policy
TRAJECTORY = "trajectory.csv"  # the ego and every car within 200 m, each step
EVALUATION_META = "evaluation.yaml"  # policy, checkpoint, scenario, network, seeds
PASSING_TRACK_PNG = "passing_track.png"  # `report DIR`: the first overtake's track
OVERTAKE_FRAMES_PNG = "overtake_frames.png"  # `report DIR`: frames around it
WORST_TRACK_PNG = "worst_episode_track.png"  # `report DIR`: the lowest return's last 16 s
WORST_FRAMES_PNG = "worst_episode_frames.png"  # `report DIR`: frames of its end
CIRCUIT_LINE_PNG = "circuit_line.png"  # `report DIR` on a circuit: hairpin and S-curve

EVALUATION_OUTPUTS = (
    EVALUATION,
    TRAJECTORY,
    SUMMARY,
    PASSING_TRACK_PNG,
    OVERTAKE_FRAMES_PNG,
    WORST_TRACK_PNG,
    WORST_FRAMES_PNG,
)
"""What a new evaluation replaces in its folder."""


def distil_rounds(checkpoint_out: Path) -> Path:
    """``distil --out F.pt`` also writes its rounds as ``F.csv``."""
    return checkpoint_out.with_suffix(".csv")


def check_output_dir(path: str | Path, what: str, create: bool = True) -> Path:
    """``path`` as a folder a command can write into, checked before the work starts.

    Refuses a path that is not a folder and a folder (or, when it is missing and not to
    be created, its nearest existing parent) that a file cannot be created in, probed by
    creating and removing one. ``create`` makes a missing folder (with its parents).

    Raises:
        ConfigError: one line, naming ``what`` (e.g. ``--out``) and ``path``.
    """
    path = Path(path)
    try:
        return _check_output_dir(path, what, create)
    except OSError as exc:  # e.g. a parent that cannot be searched
        raise ConfigError(f"{what}: cannot use {path} ({os_reason(exc)})") from exc


def _check_output_dir(path: Path, what: str, create: bool) -> Path:
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{what}: {path} is a file, not a folder")
    if not path.exists():
        if not create:
            _check_creatable(path, what)
            return path
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"{what}: cannot create folder {path} ({os_reason(exc)})") from exc
    _probe(path, what)
    return path


def check_output_file(path: str | Path, what: str) -> Path:
    """``path`` as a file a command can write (atomically, beside it), checked before the
    work starts: not a folder, in a folder that exists or can be created, writable.
    Creates nothing.

    Raises:
        ConfigError: one line, naming ``what`` (e.g. ``--out``) and ``path``.
    """
    path = Path(path)
    try:
        return _check_output_file(path, what)
    except OSError as exc:  # e.g. a parent that cannot be searched
        raise ConfigError(f"{what}: cannot use {path} ({os_reason(exc)})") from exc


def _check_output_file(path: Path, what: str) -> Path:
    if path.is_dir():
        raise ConfigError(f"{what}: {path} is a folder, not a file")
    parent = path.parent
    if parent.exists() and not parent.is_dir():
        raise ConfigError(f"{what}: cannot write {path}: {parent} is a file, not a folder")
    if parent.is_dir():
        _probe(parent, what)
    else:
        _check_creatable(parent, what)
    return path


def _check_creatable(path: Path, what: str) -> None:
    """A missing ``path`` could be created: its nearest existing parent is a writable folder."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"{what}: cannot create {path}: {parent} is a file, not a folder")
            reason = _unwritable(parent)
            if reason is not None:
                raise ConfigError(
                    f"{what}: cannot create {path}: cannot write into {parent} ({reason})"
                )
            return


def _probe(folder: Path, what: str) -> None:
    """Create and remove a file in ``folder``, or a :class:`ConfigError` saying why not."""
    reason = _unwritable(folder)
    if reason is not None:
        raise ConfigError(f"{what}: cannot write into {folder} ({reason})")


def _unwritable(folder: Path) -> str | None:
    """Why no file can be created in ``folder`` (tried, then removed), or ``None``."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".write-test-")
    except OSError as exc:
        return exc.strerror or str(exc) or type(exc).__name__
    os.close(fd)
    os.unlink(name)
    return None


def os_reason(exc: OSError) -> str:
    """The short reason of an OS error (``No space left on device``), for one-line messages."""
    return exc.strerror or str(exc) or type(exc).__name__
