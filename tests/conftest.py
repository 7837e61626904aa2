"""Shared fixtures: the repository's shipped networks and scenarios, parsed once."""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
NETWORKS = ROOT / "networks"
ROUTES = ROOT / "routes"
LEFT_NET = NETWORKS / "ring-r200-lefthand.net.xml"
RIGHT_NET = NETWORKS / "ring-r200-righthand.net.xml"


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


def shared_models(agent: Any, obs_size: int, action_size: int) -> Any:
    """Fresh A3C networks and SharedRMSprop optimizers for ``agent`` (not in shared memory)."""
    from sumo_rl_drive.a3c.networks import build_models
    from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
    from sumo_rl_drive.a3c.worker import SharedModels

    actor, critic = build_models(obs_size, action_size, agent)
    return SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=1e-3),
        SharedRMSprop(critic.parameters(), lr=1e-3),
    )
