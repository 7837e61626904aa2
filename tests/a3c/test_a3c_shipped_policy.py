"""The shipped policy loads with the safe loader and acts on a real observation shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sumo_rl_drive.a3c.checkpoint import load_policy
from sumo_rl_drive.env.observation import OBS_SIZE

SHIPPED = Path(__file__).resolve().parents[2] / "agents" / "highway-a3c.pt"


def test_shipped_policy_loads_and_acts_deterministically() -> None:
    actor, meta = load_policy(SHIPPED)
    assert meta["obs_size"] == OBS_SIZE and meta["action_size"] == 2
    assert meta["global_step"] > 1_000_000
    obs = np.zeros(OBS_SIZE, dtype=np.float32)
    a1, a2 = actor.act(obs), actor.act(obs)
    assert a1.shape == (2,) and np.all(np.abs(a1) <= 1.0)
    np.testing.assert_array_equal(a1, a2)  # the mean action: deterministic
