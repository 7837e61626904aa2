"""``sumo-rl-drive bench`` (env side): the figures come from real runs and fit together."""

from __future__ import annotations

import statistics

import pytest
from helpers import ROUTES

from sumo_rl_drive.bench import measure_env

pytestmark = pytest.mark.sumo


def test_env_bench_figures() -> None:
    r = measure_env(ROUTES / "highway.yaml", steps=300, seed=0)
    raw, floor, env = (
        r["raw_sumo_steps_per_s"],
        r["libsumo_floor_steps_per_s"],
        r["env_steps_per_s"],
    )
    assert r["cars"] > 0 and r["resets"] >= 1  # random actions end episodes within 300 steps
    assert raw > 0 and floor > 0 and env > 0
    assert r["env_over_raw"] == pytest.approx(env / raw, abs=1e-3)
    assert r["floor_over_raw"] == pytest.approx(floor / raw, abs=1e-3)
    assert r["env_over_floor"] == pytest.approx(env / floor, abs=1e-3)
    assert r["reset_ms"] > 0  # a duration; how long is the benchmark's business, not a test's


def test_the_step_breakdown_command(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from sumo_rl_drive.a3c.breakdown import PART_LABELS
    from sumo_rl_drive.cli import main

    assert main(["bench", "--breakdown", "--steps", "300", "--agent", "a3c-road-frame"]) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(PART_LABELS) <= set(r)
    assert r["env_sim"] > 0 and r["env_python"] > 0 and r["update"] > 0  # all measured
    assert sum(r[k] for k in PART_LABELS) == pytest.approx(r["total"], rel=1e-6)


def test_env_bench_rounds_report_medians_and_each_round() -> None:
    r = measure_env(ROUTES / "highway.yaml", steps=200, seed=0, rounds=3)
    assert r["rounds"] == 3 and r["resets"] >= 1
    for key in ("raw_sumo_steps_per_s", "libsumo_floor_steps_per_s", "env_steps_per_s",
                "env_over_raw", "floor_over_raw", "env_over_floor"):  # fmt: skip
        each = r[f"{key}_rounds"]
        assert len(each) == 3 and all(v > 0 for v in each)
        assert r[key] == pytest.approx(statistics.median(each), abs=1e-3), key
    # each round's ratio is its own rates' ratio (not a ratio of medians)
    for env, floor, ratio in zip(
        r["env_steps_per_s_rounds"],
        r["libsumo_floor_steps_per_s_rounds"],
        r["env_over_floor_rounds"],
        strict=True,
    ):
        assert ratio == pytest.approx(env / floor, abs=1e-3)
    assert "env_over_floor_rounds" not in measure_env(ROUTES / "highway.yaml", 50, 0)
