"""Typed errors of sumo-rl-drive. The CLI turns each into a one-line message and exit 2."""

from __future__ import annotations

import faulthandler
import io
import sys


def enable_crash_traces() -> None:
    """Have a fatal signal (a segfault inside libsumo) print this process's Python stack on
    stderr before it dies; a no-op where stderr has no file descriptor (a test's capture)."""
    try:
        faulthandler.enable(sys.stderr)
    except (AttributeError, ValueError, io.UnsupportedOperation):
        pass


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
