"""Periodic evaluation during training: evaluations.csv, best.pt by the documented rule,
and both carried over a --resume (toy env, real processes)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import pytest
from helpers import make_toy_env, toy_evaluator, toy_factory

from sumo_rl_drive.a3c.checkpoint import read_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.periodic_eval import (
    EVALUATION_COLUMNS,
    EvalResult,
    PeriodicEvaluation,
    score,
)
from sumo_rl_drive.a3c.trainer import TrainConfig, train

pytestmark = pytest.mark.slow
AGENT = AgentConfig(hidden_sizes=(16,), report_every=500, checkpoint_every=1000)
# 0.5 ms a step: 1,000 steps on 2 workers take >= 0.25 s, several 50 ms supervision ticks,
# so an evaluation falls between the schedule's multiples on however fast a machine (CI
# once ran all 2,500 steps within one tick and logged only the final evaluation)
SLOW_TOY = toy_factory(step_s=0.0005)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _config(out: Path, steps: int, resume: bool = False, **kw: Any) -> TrainConfig:
    evaluation = PeriodicEvaluation(toy_evaluator, every=1000)
    return TrainConfig(
        **kw,
        env_factory=SLOW_TOY,
        agent=AGENT,
        out_dir=out,
        steps=steps,
        workers=2,
        resume=resume,
        evaluation=evaluation,
    )


def test_evaluations_and_the_best_snapshot_over_a_resume(tmp_path: Path) -> None:
    train(_config(tmp_path, 2500))
    rows = _rows(tmp_path / "evaluations.csv")
    assert list(rows[0]) == list(EVALUATION_COLUMNS)
    steps = [int(r["global_step"]) for r in rows]
    assert steps[-1] == 2500 and steps == sorted(set(steps)) and len(steps) >= 2
    # the first supervision tick at or past each multiple of 1000, and the final weights
    assert all(s >= 1000 * (k + 1) for k, s in enumerate(steps[:-1]))
    best = read_checkpoint(tmp_path / "best.pt")  # a checkpoint evaluate --checkpoint takes
    by_step = {int(r["global_step"]): r for r in rows}
    results = {
        s: EvalResult(
            "toy", 3, float(r["mean_return"]), int(r["collisions"]), int(r["offroad"]), 0.0, 99.0
        )
        for s, r in by_step.items()
    }
    winner = min(results, key=lambda s: (score([results[s]]), s))  # ties: the earlier one
    assert best.progress.global_step == winner
    train(_config(tmp_path, 8000, resume=True))
    more = [int(r["global_step"]) for r in _rows(tmp_path / "evaluations.csv")]
    assert more[: len(steps)] == steps and more[-1] == 8000
    # the schedule goes on after the resume
    assert any(3000 <= s < 8000 for s in more)


def test_the_rule_counts_crashes_first_then_return() -> None:
    safe_slow = EvalResult("a", 5, 100.0, 0, 0, 0.0, 80.0)
    fast_crash = EvalResult("a", 5, 900.0, 1, 0, 1.0, 120.0)
    offroad = EvalResult("a", 5, 900.0, 0, 1, 0.0, 120.0)
    assert score([safe_slow]) < score([fast_crash]) == score([offroad])
    assert score([safe_slow, EvalResult("b", 5, 300.0, 0, 0, 0.0, 80.0)]) == (0.0, -200.0)
    # a share of the episodes: 1 bad end in 10 equals 1 in 10, whatever the settings
    assert (
        score([EvalResult("a", 10, 0.0, 1, 0, 0.0, 80.0)])[0] == score([fast_crash, safe_slow])[0]
    )


def test_tensorboard_events_follow_the_csvs_over_a_resume(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")  # the test extra installs it
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    train(_config(tmp_path, 2000, tensorboard=True))
    train(_config(tmp_path, 3000, resume=True, tensorboard=True))
    events = EventAccumulator(str(tmp_path / "tensorboard"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"train/mean_return", "learner/entropy", "eval/toy/mean_return"} <= tags
    progress = [int(r["global_step"]) for r in _rows(tmp_path / "progress.csv")]
    assert [e.step for e in events.Scalars("train/episodes")] == progress
    evals = [int(r["global_step"]) for r in _rows(tmp_path / "evaluations.csv")]
    assert [e.step for e in events.Scalars("eval/toy/mean_return")] == evals


def test_tensorboard_without_the_package_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import builtins

    from sumo_rl_drive.errors import ConfigError

    real_import = builtins.__import__

    def no_tensorboard(name: str, *args: Any, **kwargs: Any) -> Any:
        if name == "tensorboard":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_tensorboard)
    with pytest.raises(ConfigError, match=r"pip install -e '\.\[tensorboard\]'"):
        _config(tmp_path, 100, tensorboard=True)
    assert not any(tmp_path.iterdir())


def test_a_resume_drops_a_best_snapshot_from_after_its_checkpoint(tmp_path: Path) -> None:
    from helpers import shared_models

    from sumo_rl_drive.a3c import run_folder
    from sumo_rl_drive.a3c.checkpoint import Progress, save_checkpoint

    shared = shared_models(AGENT, 3, 2)
    for step, name in ((1000, "kept"), (2000, "best.pt")):
        save_checkpoint(tmp_path / name, shared, AGENT, 3, 2, Progress(step), 0, ())
    run_folder.repair_reports(tmp_path, Progress(1500))  # the checkpoint's step: 1500
    assert not (tmp_path / "best.pt").exists()
    save_checkpoint(tmp_path / "best.pt", shared, AGENT, 3, 2, Progress(1000), 0, ())
    run_folder.repair_reports(tmp_path, Progress(1500))
    assert (tmp_path / "best.pt").exists()  # from before the checkpoint: still the best


@pytest.mark.parametrize("leftover", ["best.pt", "evaluations.csv", "learner.csv", "tensorboard"])
def test_a_fresh_run_refuses_a_folder_with_a_runs_outputs(tmp_path: Path, leftover: str) -> None:
    from sumo_rl_drive.errors import ConfigError

    (tmp_path / leftover).mkdir() if leftover == "tensorboard" else (tmp_path / leftover).touch()
    with pytest.raises(ConfigError, match=f"already holds a run \\({leftover}\\)"):
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10))


def test_the_cli_defaults_are_the_training_defaults() -> None:
    from sumo_rl_drive.cli import build_parser
    from sumo_rl_drive.training import EvalOptions

    a = build_parser().parse_args(["train", "--out", "x"])
    defaults = EvalOptions()
    assert (a.eval_every, a.eval_episodes, a.eval_seed) == (
        defaults.every,
        defaults.episodes,
        defaults.seed,
    )
    assert a.eval_scenario is None and defaults.scenarios == ()  # both: the training scenario
