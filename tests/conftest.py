"""Shared fixtures: the repository's shipped networks and scenarios, parsed once."""

from __future__ import annotations

import copy
import tempfile
from typing import Any

import pytest
import yaml
from helpers import LEFT_NET, RIGHT_NET, ROUTES


@pytest.fixture(scope="session")
def left_geometry() -> Any:
    """RoadGeometry of the shipped left-hand ring (sumolib only, no simulation)."""
    from sumo_rl_drive.sim.road import RoadGeometry

    return RoadGeometry.from_net_file(LEFT_NET)


@pytest.fixture(scope="session")
def right_geometry() -> Any:
    """RoadGeometry of the shipped right-hand ring."""
    from sumo_rl_drive.sim.road import RoadGeometry

    return RoadGeometry.from_net_file(RIGHT_NET)


@pytest.fixture
def highway_dict() -> dict[str, Any]:
    """``routes/highway.yaml`` as a dict, its network given as an absolute path."""
    raw = yaml.safe_load((ROUTES / "highway.yaml").read_text(encoding="utf-8"))
    raw = copy.deepcopy(raw)
    raw["network"]["file"] = str(LEFT_NET)
    return raw


@pytest.fixture(autouse=True)
def _sumo_temp_files_in_tmp_path(request: pytest.FixtureRequest) -> None:
    """SUMO tests: the bridge's temporary route files go below the test's tmp_path."""
    if request.node.get_closest_marker("sumo") is not None:
        tmp_path = request.getfixturevalue("tmp_path")
        request.getfixturevalue("monkeypatch").setattr(tempfile, "tempdir", str(tmp_path))


@pytest.fixture(autouse=True)
def _torch_numerics_restored() -> Any:
    """Tests that run a worker loop or a parameter server in-process call
    ``set_learner_numerics`` (one thread, denormals flushed: process-wide); undo it after
    each test, so that later tests (hypothesis draws subnormal floats) see the defaults."""
    import torch

    threads = torch.get_num_threads()
    yield
    torch.set_flush_denormal(False)
    torch.set_num_threads(threads)


@pytest.fixture(autouse=True)
def _signal_handlers_restored(request: pytest.FixtureRequest) -> Any:
    """A test that leaves SIGINT or SIGTERM handled otherwise than it found them (an
    in-process worker ignores SIGINT) would pass that on to every later test's child
    processes, which inherit an ignored signal: restore both after each test, and warn
    naming the test."""
    import signal
    import warnings

    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in before.items():
        now = signal.getsignal(sig)
        if now is not handler:
            signal.signal(sig, handler)
            warnings.warn(
                f"{request.node.nodeid} left {sig.name} handled by {now!r}: restored",
                stacklevel=1,
            )
