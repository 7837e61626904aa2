"""Real multiprocess training runs on the toy env: reports, resume, faults, learning."""

from __future__ import annotations

import csv
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import make_toy_env, toy_factory

from sumo_rl_drive.a3c.bench import bench_learner
from sumo_rl_drive.a3c.checkpoint import all_finite, load_policy, read_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.run_stats import LEARNER_COLUMNS, PROGRESS_COLUMNS
from sumo_rl_drive.a3c.trainer import TrainConfig, TrainerStatus, train
from sumo_rl_drive.errors import TrainingError
from sumo_rl_drive.report.plots import plot_training

pytestmark = pytest.mark.slow

AGENT = AgentConfig(
    hidden_sizes=(32, 32),
    lr_actor=1e-3,
    lr_critic=1e-3,
    t_max=20,
    report_every=500,
    checkpoint_every=1000,
)


def _csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _check_reports(out: Path, steps: int) -> tuple[list[dict[str, str]], list[dict[str, str]]]:
    header, episodes = _csv(out / "episodes.csv")
    assert header == list(EPISODE_COLUMNS)
    header, progress = _csv(out / "progress.csv")
    assert header == list(PROGRESS_COLUMNS)
    numbers = [int(r["episode"]) for r in episodes]
    assert numbers == list(range(1, len(episodes) + 1))
    for r in episodes:
        assert 1 <= int(r["global_step"]) <= steps
        assert r["end"] in {"collision", "offroad", "time_limit"}
        assert int(r["collisions"]) == (r["end"] == "collision")
        assert float(r["sim_time_s"]) == pytest.approx(0.1 * int(r["steps"]))
    marks = [int(r["global_step"]) for r in progress]
    assert marks == sorted(set(marks)) and marks[-1] == steps
    assert all(m % AGENT.report_every == 0 for m in marks)
    walls = [float(r["wall_time_s"]) for r in progress]
    assert walls == sorted(walls)
    assert int(progress[-1]["episodes"]) == len(episodes)
    header, learner = _csv(out / "learner.csv")
    assert header == list(LEARNER_COLUMNS)
    assert [int(r["global_step"]) for r in learner] == marks  # one row per progress row
    # a window the trainer's 50 ms ticks passed over quickly can hold no update's message
    with_updates = [r for r in learner if int(r["updates"]) > 0]
    assert len(with_updates) >= len(learner) / 2
    for r in with_updates:
        assert float(r["skipped_fraction"]) == 0.0
        assert float(r["entropy"]) > 0 and float(r["actor_grad_norm"]) > 0
    return episodes, progress


def test_two_workers_write_reports_checkpoint_config_and_plots(tmp_path: Path) -> None:
    summary = train(
        TrainConfig(
            env_factory=toy_factory(step_s=0.0002),  # a run of several supervision ticks
            agent=AGENT,
            out_dir=tmp_path,
            steps=3000,
            workers=2,
            seed=1,
            resolved_config={"scenario": {"name": "toy"}},
        )
    )
    assert summary.global_step == 3000 and summary.worker_restarts == 0
    episodes, progress = _check_reports(tmp_path, 3000)
    assert {r["worker"] for r in episodes} <= {"0", "1"}
    assert summary.episodes == len(episodes)
    assert float(progress[-1]["sim_time_s"]) == pytest.approx(300.0)  # 3000 steps of 0.1 s
    assert summary.sim_time_s == pytest.approx(300.0)
    assert summary.steps_per_s > 0 and len(summary.worker_peak_rss_mb) == 2
    assert all(mb > 10 for mb in summary.worker_peak_rss_mb)
    policy, ckpt = load_policy(tmp_path / "checkpoint.pt")
    assert ckpt.progress.global_step == 3000 and ckpt.progress.episodes == len(episodes)
    assert policy.act(np.zeros(3, dtype=np.float32)).shape == (2,)
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["scenario"] == {"name": "toy"} and config["train"]["seed"] == 1
    assert config["agent"]["hidden_sizes"] == [32, 32]
    assert {"python", "torch", "numpy"} <= set(config["versions"])
    for png in plot_training(tmp_path):
        assert png.stat().st_size > 0


def test_resume_continues_the_global_step_without_duplicate_rows(tmp_path: Path) -> None:
    train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=2000))
    first_episodes = (tmp_path / "episodes.csv").read_text().splitlines()
    first_progress = (tmp_path / "progress.csv").read_text().splitlines()
    # what a run killed after its checkpoint leaves: rows beyond it and a torn line
    with open(tmp_path / "episodes.csv", "a") as f:
        f.write("0,999,2600,10,1.0,3.0,offroad,0,90.0,9.9\n1,1000,27")
    with open(tmp_path / "progress.csv", "a") as f:
        f.write("2500,999,250.0,1.0,0.0,100.0,9.9\n")
    summary = train(
        TrainConfig(
            env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=4000, resume=True
        )
    )
    assert summary.global_step == 4000
    episodes, progress = _check_reports(tmp_path, 4000)
    assert (tmp_path / "episodes.csv").read_text().splitlines()[: len(first_episodes)] == (
        first_episodes
    )
    marks = [int(r["global_step"]) for r in progress]
    kept = (tmp_path / "progress.csv").read_text().splitlines()[: len(first_progress)]
    assert kept == first_progress and marks[len(first_progress) - 2] == 2000
    assert "999" not in {r["episodes"] for r in progress}  # the row beyond it, dropped
    assert len(marks) > len(first_progress) - 1  # new rows (a loaded trainer may merge some)
    assert all(int(r["global_step"]) > 2000 for r in episodes[len(first_episodes) - 1 :])
    assert read_checkpoint(tmp_path / "checkpoint.pt").progress.global_step == 4000
    assert summary.sim_time_s == pytest.approx(400.0)
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["train"]["resumed_from_step"] == 2000


def test_init_from_starts_a_new_run_from_the_checkpoint_weights(tmp_path: Path) -> None:
    train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path / "a", steps=2000))
    source = read_checkpoint(tmp_path / "a" / "checkpoint.pt")
    still = AGENT.model_copy(update={"lr_actor": 1e-12, "lr_critic": 1e-12})  # ~frozen weights
    summary = train(
        TrainConfig(
            env_factory=make_toy_env,
            agent=still,
            out_dir=tmp_path / "b",
            steps=1000,
            init_from=tmp_path / "a" / "checkpoint.pt",
        )
    )
    assert summary.global_step == 1000  # counters start from 0, not from 2000
    episodes, _ = _check_reports(tmp_path / "b", 1000)
    assert int(episodes[0]["episode"]) == 1
    tuned = read_checkpoint(tmp_path / "b" / "checkpoint.pt").payload["actor"]
    for name, value in source.payload["actor"].items():
        if name.endswith(("weight", "bias")):
            assert np.allclose(tuned[name].numpy(), value.numpy(), atol=1e-6), name
    config = yaml.safe_load((tmp_path / "b" / "config.yaml").read_text())
    record = config["train"]["init_from"]
    assert record["global_step"] == 2000 and len(record["sha256"]) == 64
    train(
        TrainConfig(
            env_factory=make_toy_env, agent=still, out_dir=tmp_path / "b", steps=1500, resume=True
        )
    )
    resumed = yaml.safe_load((tmp_path / "b" / "config.yaml").read_text())
    assert resumed["train"]["init_from"] == record  # a resume keeps where the weights came from


class KillOnce:
    """Monitor hook: SIGKILL worker ``slot`` once the global step reaches ``at_step``."""

    def __init__(self, at_step: int, slot: int = 0) -> None:
        self.at_step, self.slot = at_step, slot
        self.killed_pid: int | None = None

    def __call__(self, status: TrainerStatus) -> None:
        pid = status.worker_pids.get(self.slot)
        if self.killed_pid is None and status.global_step >= self.at_step and pid:
            os.kill(pid, signal.SIGKILL)
            self.killed_pid = pid


def test_a_killed_worker_is_replaced_and_the_run_finishes(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    killer = KillOnce(at_step=500)
    slow = toy_factory(step_s=0.0005)  # the other worker's 3,500 steps take >= 1.75 s
    summary = train(
        TrainConfig(env_factory=slow, agent=AGENT, out_dir=tmp_path, steps=4000, monitor=killer)
    )
    assert killer.killed_pid is not None
    assert summary.global_step == 4000 and summary.worker_restarts == 1
    err = capfd.readouterr().err
    assert f"worker 0 (pid {killer.killed_pid}) died: killed by signal 9" in err
    assert "worker 0 replaced" in err
    _check_reports(tmp_path, 4000)


def test_env_crashes_are_survived_then_given_up_on(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    summary = train(
        TrainConfig(
            env_factory=toy_factory(die_after=1200), agent=AGENT, out_dir=tmp_path / "a", steps=3000
        )
    )
    assert summary.global_step == 3000 and summary.worker_restarts >= 1
    assert "died: exit 3" in capfd.readouterr().err
    with pytest.raises(TrainingError, match="giving up"):
        train(
            TrainConfig(
                env_factory=toy_factory(die_after=200),
                agent=AGENT,
                out_dir=tmp_path / "b",
                steps=100_000,
                max_worker_restarts=1,
            )
        )


def test_workers_that_do_not_exit_are_terminated(tmp_path: Path) -> None:
    """Workers whose env never closes would keep the run alive: it ends only because the
    trainer terminates them after the join timeout."""
    summary = train(
        TrainConfig(
            env_factory=toy_factory(hang_on_close=True),
            agent=AGENT,
            out_dir=tmp_path,
            steps=1000,
            join_timeout_s=1.0,
        )
    )
    assert summary.global_step == 1000 and summary.worker_restarts == 0
    _check_reports(tmp_path, 1000)


def test_a_fatal_worker_error_saves_the_steps_reached(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A NaN reward is a fatal env error: the run stops, but its finite weights are saved
    at the step reached, not only at the last periodic checkpoint (here: step 0)."""
    agent = AGENT.model_copy(update={"checkpoint_every": 100_000})
    with pytest.raises(TrainingError, match="non-finite obs or reward") as info:
        train(
            TrainConfig(
                env_factory=toy_factory(nan_after=1500),
                agent=agent,
                out_dir=tmp_path,
                steps=100_000,
            )
        )
    assert "\n" not in str(info.value)
    assert "stopped by the error below; checkpoint saved" in capfd.readouterr().err
    ckpt = read_checkpoint(tmp_path / "checkpoint.pt")
    assert 1500 <= ckpt.progress.global_step <= 3100
    _, episodes = _csv(tmp_path / "episodes.csv")
    assert ckpt.progress.episodes == len(episodes)  # so that --resume lines up
    actor, critic = build_models(3, 2, agent)
    actor.load_state_dict(ckpt.payload["actor"])
    critic.load_state_dict(ckpt.payload["critic"])
    assert all_finite(actor) and all_finite(critic)


def test_training_improves_the_return(tmp_path: Path) -> None:
    # one worker: the run is deterministic (fixed seeds, single-threaded torch)
    summary = train(
        TrainConfig(
            env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=12_000, workers=1, seed=3
        )
    )
    _, episodes = _csv(tmp_path / "episodes.csv")
    returns = [float(r["return"]) for r in episodes]
    early, late = np.mean(returns[:20]), np.mean(returns[-20:])
    assert late > early + 30.0, (early, late)
    assert summary.mean_return is not None


def test_bench_reports_throughput_and_memory() -> None:
    slow = toy_factory(step_s=0.0002)  # each run outlasts several supervision polls
    # 5,000 steps: the learner's share of the 1-worker run is larger than the one tick
    # (50 ms) its timing may be off by
    figures = bench_learner(slow, AGENT, steps_per_run=5000, seed=0)
    for key in (
        "bare_env_steps_per_s",
        "a3c_1_worker_steps_per_s",
        "a3c_2_workers_steps_per_s",
        "ratio_1_worker_to_bare",
        "ratio_2_workers_to_1_worker",
    ):
        assert figures[key] > 0, key
    assert figures["bare_env_steps_per_s"] > figures["a3c_1_worker_steps_per_s"]
    assert len(figures["peak_rss_mb_1_worker"]) == 1
    assert len(figures["peak_rss_mb_2_workers"]) == 2
    overhead = 1e3 / figures["a3c_1_worker_steps_per_s"] - 1e3 / figures["bare_env_steps_per_s"]
    assert figures["learner_overhead_ms"] == pytest.approx(overhead)
    assert figures["rounds"] == 1 and "ratio_1_worker_to_bare_rounds" not in figures


def test_bench_rounds_report_medians_and_each_round() -> None:
    slow = toy_factory(step_s=0.0002)  # each run outlasts several supervision polls
    figures = bench_learner(slow, AGENT, steps_per_run=2000, seed=0, rounds=3)
    for key in ("bare_env_steps_per_s", "ratio_1_worker_to_bare", "learner_overhead_ms"):
        rounds = figures[f"{key}_rounds"]
        assert len(rounds) == 3 and figures[key] == sorted(rounds)[1], key
    assert len(figures["peak_rss_mb_2_workers"]) == 6  # every worker process of every round


def test_a_round_too_short_to_time_is_left_out_of_the_median(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from sumo_rl_drive.a3c import bench

    overheads = iter([0.3, float("nan"), 0.1])
    monkeypatch.setattr(bench, "_one_round", lambda *args: {"learner_overhead_ms": next(overheads)})
    figures = bench_learner(make_toy_env, AGENT, steps_per_run=10, seed=0, rounds=3)
    assert figures["learner_overhead_ms"] == pytest.approx(0.2)  # the median of 0.3 and 0.1


def test_workers_csv_has_a_row_per_launch(tmp_path: Path) -> None:
    killed: list[int] = []

    def monitor(status: TrainerStatus) -> None:
        if not killed and status.global_step > 800 and len(status.worker_pids) == 2:
            killed.append(status.worker_pids[0])
            os.kill(status.worker_pids[0], signal.SIGKILL)

    # 0.5 ms a step: after the kill the other worker alone needs >= 3.6 s for the rest,
    # time for the replacement to start on however fast a machine
    train(TrainConfig(env_factory=toy_factory(step_s=0.0005), agent=AGENT, out_dir=tmp_path,
                      steps=8000, workers=2, seed=5, monitor=monitor))  # fmt: skip
    header, rows = _csv(tmp_path / "workers.csv")
    assert header == ["worker", "launch", "node", "pid", "start_wall_s", "end_wall_s", "exit"]
    launches = sorted((r["worker"], r["launch"]) for r in rows)
    assert launches == [("0", "0"), ("0", "1"), ("1", "0")]
    by_launch = {(r["worker"], r["launch"]): r for r in rows}
    assert by_launch[("0", "0")]["exit"] == "signal 9"
    assert int(by_launch[("0", "0")]["pid"]) == killed[0]
    assert by_launch[("0", "1")]["exit"] == "ok" and by_launch[("1", "0")]["exit"] == "ok"
    for r in rows:
        assert r["node"] and 0 <= float(r["start_wall_s"]) <= float(r["end_wall_s"])
