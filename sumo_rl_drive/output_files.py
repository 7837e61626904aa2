"""The names of every file the package writes into a run or evaluation folder.

One home, so that the writer (trainer, evaluation, plots) and every reader (``--resume``,
``report``, the tests) spell a name the same way. See docs/design.md for what each holds.
"""

from __future__ import annotations

from pathlib import Path

# a training run folder (``train --out DIR``)
CONFIG = "config.yaml"  # the resolved scenario, reward, agent, run settings and versions
CHECKPOINT = "checkpoint.pt"  # weights, optimizer statistics, counters (a3c/checkpoint.py)
EPISODES = "episodes.csv"  # one row per finished episode
PROGRESS = "progress.csv"  # one row per report window
RETURN_PNG = "return.png"  # `report DIR`: episode return over the global step
COLLISIONS_PNG = "collisions.png"  # `report DIR`: collisions per 1000 s simulated

# an evaluation folder (``evaluate --out DIR``)
EVALUATION = "evaluation.csv"  # one row per episode: the behaviour metrics
SUMMARY = "summary.csv"  # mean and std of each metric per policy
TRAJECTORY = "trajectory.csv"  # the ego and every car within 200 m, each step
EVALUATION_META = "evaluation.yaml"  # policy, checkpoint, scenario, network, seeds
PASSING_TRACK_PNG = "passing_track.png"  # `report DIR`: the first overtake's track
OVERTAKE_FRAMES_PNG = "overtake_frames.png"  # `report DIR`: frames around it

EVALUATION_OUTPUTS = (
    EVALUATION,
    TRAJECTORY,
    SUMMARY,
    PASSING_TRACK_PNG,
    OVERTAKE_FRAMES_PNG,
)
"""What a new evaluation replaces in its folder."""


def distil_rounds(checkpoint_out: Path) -> Path:
    """``distil --out F.pt`` also writes its rounds as ``F.csv``."""
    return checkpoint_out.with_suffix(".csv")
