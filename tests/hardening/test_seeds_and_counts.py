"""Hardening: one seed range everywhere; counts the machine can hold.

Every bad input is one line on stderr, exit code 2, nothing written or lost. The tests
run as root: an unwritable place is a path below ``/proc`` or a monkeypatched failure.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from hardening_helpers import AGENT, CHECKPOINT, SCENARIO, one_line_error, train_argv
from helpers import make_toy_env

from sumo_rl_drive.a3c.bench import bench_learner
from sumo_rl_drive.a3c.train_config import max_workers
from sumo_rl_drive.a3c.trainer import TrainConfig
from sumo_rl_drive.distillation import DistilConfig, distil
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.seeds import MAX_SEED

# --- A: seeds ------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", ["-1", str(MAX_SEED + 1), str(2**64)])
@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", "--policy", "keep-lane"],
        ["results", "run", "--checkpoint", str(CHECKPOINT)],
        ["distil", "--checkpoint", str(CHECKPOINT)],
        ["train", "--scenario", str(SCENARIO)],
        ["scenario", "build", str(SCENARIO)],
        ["bench"],
        ["bench", "--learner"],
    ],
    ids=lambda c: " ".join(c[:2]) if isinstance(c, list) else c,
)
def test_a_seed_out_of_range_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str], seed: str
) -> None:
    out = tmp_path / "out"
    argv = [*command, "--seed", seed]
    if command[0] != "bench":
        argv += ["--out", str(out / "x.pt" if command[0] == "distil" else out)]
    line = one_line_error(capsys, argv)
    assert f"--seed: seed {int(seed)} is outside [0, {MAX_SEED}]" in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("command", "last"),
    [
        (["evaluate", "--policy", "keep-lane", "--episodes", "3"], 2),
        (["results", "run", "--checkpoint", str(CHECKPOINT), "--episodes", "3"], 2),
        (
            ["distil", "--checkpoint", str(CHECKPOINT), "--rounds", "2", "--episodes", "3"]
            + ["--starts", "4"],
            13,
        ),
    ],
    ids=["evaluate", "results run", "distil"],
)
def test_the_last_derived_seed_is_checked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str], last: int
) -> None:
    out = tmp_path / "out"
    seed = MAX_SEED - last + 1  # one too high: the last seed would be MAX_SEED + 1
    target = out / "x.pt" if command[0] == "distil" else out
    line = one_line_error(capsys, [*command, "--seed", str(seed), "--out", str(target)])
    assert f"--seed: seed {seed} leads to seed {MAX_SEED + 1}" in line
    assert f"choose a seed <= {seed - 1}" in line
    assert not out.exists()


def test_distil_accepts_the_highest_seed_that_fits(tmp_path: Path) -> None:
    """rounds × (episodes + starts) seeds from --seed: the highest that fits passes the
    seed check (and stops at the missing scenario, before any round)."""
    cfg = DistilConfig(rounds=2, episodes_per_round=3, starts_per_round=4, seed=MAX_SEED - 13)
    with pytest.raises(ConfigError, match="missing.yaml"):
        distil(CHECKPOINT, [tmp_path / "missing.yaml"], tmp_path / "x.pt", cfg)
    with pytest.raises(ConfigError, match="leads to seed"):
        distil(
            CHECKPOINT, [tmp_path / "missing.yaml"], tmp_path / "x.pt", DistilConfig(seed=MAX_SEED)
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("seed", [-1, MAX_SEED + 1, True, 1.5])
def test_train_config_takes_the_seed_range(tmp_path: Path, seed: Any) -> None:
    with pytest.raises(ConfigError, match="'seed'"):
        TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10, seed=seed)
    TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10, seed=MAX_SEED)


# --- B: counts -----------------------------------------------------------------------------


@pytest.mark.parametrize("steps", ["0", "-5"])
@pytest.mark.parametrize("learner", [[], ["--learner"]])
def test_bench_needs_one_step(
    capsys: pytest.CaptureFixture[str], steps: str, learner: list[str]
) -> None:
    line = one_line_error(capsys, ["bench", *learner, "--steps", steps])
    assert line == f"sumo-rl-drive: error: --steps: {steps} must be an integer >= 1"


def test_bench_learner_needs_one_step() -> None:
    with pytest.raises(ConfigError, match="steps_per_run: 0 must be >= 1"):
        bench_learner(make_toy_env, AGENT, steps_per_run=0)
    with pytest.raises(ConfigError, match="rounds: 0 must be >= 1"):
        bench_learner(make_toy_env, AGENT, steps_per_run=10, rounds=0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--learner", "--rounds", "0"], "--rounds: 0 must be >= 1"),
        (["--rounds", "0"], "--rounds: 0 must be >= 1"),
        (["--breakdown", "--rounds", "2"], "bench: --rounds does not go with --breakdown"),
    ],
)
def test_bench_rounds_are_checked(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    assert one_line_error(capsys, ["bench", *argv]) == f"sumo-rl-drive: error: {message}"


def test_train_refuses_more_workers_than_the_machine_holds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    limit, _ = max_workers()
    out = tmp_path / "run"
    line = one_line_error(capsys, train_argv(out, "--workers", str(limit + 1)))
    assert f"--workers: {limit + 1} workers is more than this machine can hold" in line
    assert f"at most {limit}" in line and "CPUs" in line and "400 MB per worker" in line
    assert not out.exists()
    with pytest.raises(ConfigError, match="'workers'.*more than this machine can hold"):
        TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, steps=10, workers=1000)


def test_the_worker_limit_is_the_lower_of_cpus_and_ram(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    pages = {"SC_PAGE_SIZE": 4096, "SC_PHYS_PAGES": 2 * 1024**3 // 4096}  # 2 GiB
    monkeypatch.setattr(os, "sysconf", lambda name: pages[name])
    limit, why = max_workers()
    assert limit == 5 and "4 × 2 CPUs" in why and "2.0 GiB RAM / 400 MB per worker = 5" in why
    pages["SC_PHYS_PAGES"] = 64 * 1024**3 // 4096
    assert max_workers()[0] == 8  # 4 per CPU
    pages["SC_PHYS_PAGES"] = 1  # a few KiB of RAM: still one worker
    assert max_workers()[0] == 1
