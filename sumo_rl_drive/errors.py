"""Typed errors of sumo-rl-drive. The CLI turns each into a one-line message and exit 2."""

from __future__ import annotations


class SumoRlDriveError(Exception):
    """Base class of every error that the CLI reports as a one-line message."""


class ConfigError(SumoRlDriveError, ValueError):
    """A scenario, reward or agent file (or dict) is invalid: names the file and the field."""


class RewardSpecError(ConfigError):
    """A reward spec names an unknown item or function, or has bad parameters."""


class SimulationError(SumoRlDriveError, RuntimeError):
    """SUMO failed to start, died, or did not insert the vehicles asked for."""


class CheckpointError(SumoRlDriveError):
    """A checkpoint file is missing, corrupt or does not match the model."""


class TrainingError(SumoRlDriveError, RuntimeError):
    """Training cannot go on (e.g. the shared model became NaN)."""
