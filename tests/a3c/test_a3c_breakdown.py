"""``step_breakdown``: the parts of a worker step add up to the step and nothing stays patched."""

from __future__ import annotations

import pytest
from helpers import ToyDriveEnv, make_toy_env

from sumo_rl_drive.a3c import worker
from sumo_rl_drive.a3c.acting import ActingView
from sumo_rl_drive.a3c.breakdown import PART_LABELS, step_breakdown
from sumo_rl_drive.a3c.config import AgentConfig


def test_the_parts_add_up_and_the_loop_is_left_as_it_was() -> None:
    def patched() -> tuple[object, ...]:
        return ToyDriveEnv.step, ActingView.__call__, worker.a3c_update, worker.sync_local

    originals = patched()
    r = step_breakdown(make_toy_env, AgentConfig(hidden_sizes=(16,)), steps=600)
    assert set(PART_LABELS) <= set(r)
    parts = [r[k] for k in PART_LABELS]
    assert all(v >= 0 for v in parts[:-1]), r  # "loop" is what the others leave
    assert sum(parts) == pytest.approx(r["total"], rel=1e-9)
    assert r["update"] > 0 and r["act"] > 0 and r["env_python"] > 0 and r["env_sim"] == 0
    assert r["steps_per_s"] > 0
    assert originals == (
        ToyDriveEnv.step,
        ActingView.__call__,
        worker.a3c_update,
        worker.sync_local,
    )
