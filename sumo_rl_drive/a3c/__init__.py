"""The multiprocess A3C learner (paper Appendix): networks, SharedRMSprop, workers, trainer.

Public API: :func:`train` with :class:`TrainConfig` -> :class:`TrainSummary`;
:func:`load_agent` -> :class:`AgentConfig`; :func:`load_policy` -> (:class:`PolicyActor`,
:class:`Checkpoint`); :func:`bench_learner`.
"""

from __future__ import annotations

from sumo_rl_drive.a3c.bench import bench_learner
from sumo_rl_drive.a3c.checkpoint import PolicyActor, load_policy
from sumo_rl_drive.a3c.config import AgentConfig, load_agent
from sumo_rl_drive.a3c.trainer import TrainConfig, TrainerStatus, TrainSummary, train

__all__ = [
    "AgentConfig",
    "PolicyActor",
    "TrainConfig",
    "TrainSummary",
    "TrainerStatus",
    "bench_learner",
    "load_agent",
    "load_policy",
    "train",
]
