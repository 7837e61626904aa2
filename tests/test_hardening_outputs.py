"""Hardening: seeds, counts, outputs, full disks, the run folder's lock, messages.

Every bad input is one line on stderr (``sumo-rl-drive: error: ...``), exit code 2, and
nothing written or lost. Most checks stop before SUMO starts and run in-process through
``cli.main``; the evaluation's replace-on-success runs on a stand-in for the episode
driver (no SUMO), once for real (``sumo``); multi-process training runs are ``slow``.

The tests run as root, for whom permissions do not stop a write, so an unwritable place
is a path below ``/proc`` (nothing can be created there) or a monkeypatched failure,
never a ``chmod``.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import torch
import yaml
from helpers import ROOT, ROUTES, make_toy_env, shared_models

from sumo_rl_drive import output_files, training
from sumo_rl_drive.a3c import run_folder, trainer
from sumo_rl_drive.a3c.bench import bench_learner
from sumo_rl_drive.a3c.checkpoint import Progress, read_checkpoint, save_checkpoint
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.train_config import max_workers
from sumo_rl_drive.a3c.trainer import TrainConfig, train
from sumo_rl_drive.cli import main
from sumo_rl_drive.distillation import DistilConfig, distil_guard
from sumo_rl_drive.errors import CheckpointError, ConfigError, SimulationError, TrainingError
from sumo_rl_drive.evaluation import evaluate as evaluate_module
from sumo_rl_drive.evaluation.metrics import METRIC_COLUMNS
from sumo_rl_drive.evaluation.results import results_table
from sumo_rl_drive.report.csv_log import CsvLog
from sumo_rl_drive.seeds import MAX_SEED

CHECKPOINT = ROOT / "agents" / "highway-a3c.pt"
SCENARIO = ROUTES / "highway.yaml"
PAPER_AGENT = ROOT / "agents" / "a3c-paper.yaml"
NOWHERE = "/proc/nope/out"  # nothing can be created below /proc, not even by root
AGENT = AgentConfig(
    hidden_sizes=(32, 32),
    lr_actor=1e-3,
    lr_critic=1e-3,
    t_max=20,
    report_every=500,
    checkpoint_every=1000,
)


def _error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run ``sumo-rl-drive ARGV``; it must fail with exit 2 and one line on stderr."""
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1 and err.endswith("\n"), err
    assert lines[0].startswith("sumo-rl-drive: error: ") and "Traceback" not in err
    return lines[0]


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every path below ``root`` with its bytes (``None`` for folders)."""
    return {
        str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(root.rglob("*"))
    }


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    """A file where the commands expect a folder."""
    path = tmp_path / "a-file"
    path.write_text("keep me\n", encoding="utf-8")
    return path


def _agent_file(tmp_path: Path) -> Path:
    path = tmp_path / "agent.yaml"
    path.write_text(yaml.safe_dump(AGENT.model_dump(mode="json")), encoding="utf-8")
    return path


def _train_argv(out: Path | str, *extra: str) -> list[str]:
    """``train`` with the shipped scenario and agent files (paths that need no cwd)."""
    return ["train", "--scenario", str(SCENARIO), "--agent", str(PAPER_AGENT), "--out", str(out),
            *extra]  # fmt: skip


def _toy_training(monkeypatch: pytest.MonkeyPatch) -> None:
    """``train`` on the scenario file, but with the toy env (no SUMO) in every worker."""
    monkeypatch.setattr(training, "HighwayEnvFactory", lambda *args, **kwargs: make_toy_env)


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
    line = _error(capsys, argv)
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
    line = _error(capsys, [*command, "--seed", str(seed), "--out", str(target)])
    assert f"--seed: seed {seed} leads to seed {MAX_SEED + 1}" in line
    assert f"choose a seed <= {seed - 1}" in line
    assert not out.exists()


def test_distil_accepts_the_highest_seed_that_fits(tmp_path: Path) -> None:
    """rounds × (episodes + starts) seeds from --seed: the highest that fits passes the
    seed check (and stops at the missing scenario, before any round)."""
    cfg = DistilConfig(rounds=2, episodes_per_round=3, starts_per_round=4, seed=MAX_SEED - 13)
    with pytest.raises(ConfigError, match="missing.yaml"):
        distil_guard(CHECKPOINT, [tmp_path / "missing.yaml"], tmp_path / "x.pt", cfg)
    with pytest.raises(ConfigError, match="leads to seed"):
        distil_guard(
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
    line = _error(capsys, ["bench", *learner, "--steps", steps])
    assert line == f"sumo-rl-drive: error: --steps: {steps} must be an integer >= 1"


def test_bench_learner_needs_one_step() -> None:
    with pytest.raises(ConfigError, match="steps_per_run: 0 must be >= 1"):
        bench_learner(make_toy_env, AGENT, steps_per_run=0)


def test_train_refuses_more_workers_than_the_machine_holds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    limit, _ = max_workers()
    out = tmp_path / "run"
    line = _error(capsys, _train_argv(out, "--workers", str(limit + 1)))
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


# --- C: outputs checked before the work ----------------------------------------------------


def _commands(out: str) -> dict[str, list[str]]:
    """Each command writing a folder, its output at ``out``."""
    return {
        "train": _train_argv(out),
        "evaluate": [
            "evaluate",
            "--policy",
            "keep-lane",
            "--scenario",
            str(SCENARIO),
            "--out",
            out,
        ],
        "results run": [
            "results",
            "run",
            "--checkpoint",
            str(CHECKPOINT),
            "--scenario",
            str(SCENARIO),
            "--out",
            out,
        ],  # fmt: skip
        "scenario build": ["scenario", "build", str(SCENARIO), "--out", out],
        "network build": ["network", "build", "--out", out],
    }


def _file_commands(out: str) -> dict[str, list[str]]:
    """Each command writing a file, its output at ``out``."""
    return {
        "reward plot": ["reward", "plot", "--out", out],
        "distil": ["distil", "--checkpoint", str(CHECKPOINT), "--out", out],
    }


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_file_where_a_folder_goes(
    a_file: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    before = _tree(a_file.parent)
    line = _error(capsys, _commands(str(a_file))[name])
    assert line == f"sumo-rl-drive: error: --out: {a_file} is a file, not a folder"
    assert _tree(a_file.parent) == before


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_folder_below_a_file(a_file: Path, capsys: pytest.CaptureFixture[str], name: str) -> None:
    before = _tree(a_file.parent)
    line = _error(capsys, _commands(str(a_file / "sub"))[name])
    assert f"--out: cannot create {a_file / 'sub'}: {a_file} is a file, not a folder" in line
    assert _tree(a_file.parent) == before


@pytest.mark.parametrize("name", list(_file_commands("x")))
def test_a_folder_where_a_file_goes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    folder = tmp_path / "out.png"
    folder.mkdir()
    line = _error(capsys, _file_commands(str(folder))[name])
    assert line == f"sumo-rl-drive: error: --out: {folder} is a folder, not a file"
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("name", [*_commands("x"), *_file_commands("x")])
def test_a_place_nothing_can_be_created_in(capsys: pytest.CaptureFixture[str], name: str) -> None:
    out = NOWHERE + ("/x.pt" if name in _file_commands("x") else "")
    line = _error(capsys, {**_commands(out), **_file_commands(out)}[name])
    assert line.startswith("sumo-rl-drive: error: --out: cannot create /proc/nope")


def _read_only(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """Files cannot be created in ``folder`` (as on a read-only file system): root ignores
    permissions, so the probe's ``mkstemp`` is made to fail there."""
    real = tempfile.mkstemp

    def mkstemp(*args: Any, **kwargs: Any) -> Any:
        if Path(kwargs.get("dir") or "").resolve() == folder.resolve():
            raise OSError(errno.EROFS, "Read-only file system")
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


@pytest.mark.parametrize("name", list(_commands("x")))
def test_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    out = tmp_path / "ro"
    out.mkdir()
    _read_only(monkeypatch, out)
    line = _error(capsys, _commands(str(out))[name])
    assert line == f"sumo-rl-drive: error: --out: cannot write into {out} (Read-only file system)"
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("name", list(_file_commands("x")))
def test_a_file_in_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    _read_only(monkeypatch, tmp_path)
    line = _error(capsys, _file_commands(str(tmp_path / "x.pt"))[name])
    assert (
        line == f"sumo-rl-drive: error: --out: cannot write into {tmp_path} (Read-only file system)"
    )
    assert list(tmp_path.iterdir()) == []


def test_report_of_a_read_only_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "episodes.csv").write_text("episode\n", encoding="utf-8")
    _read_only(monkeypatch, tmp_path)
    line = _error(capsys, ["report", str(tmp_path)])
    assert (
        line
        == f"sumo-rl-drive: error: report: cannot write into {tmp_path} (Read-only file system)"
    )


def test_the_probes_leave_nothing_behind(tmp_path: Path) -> None:
    assert output_files.check_output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert (tmp_path / "a" / "b").is_dir() and list((tmp_path / "a" / "b").iterdir()) == []
    assert output_files.check_output_dir(tmp_path / "c", "--out", create=False) == tmp_path / "c"
    assert output_files.check_output_file(tmp_path / "d" / "e.png", "--out")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b"]


def test_distil_checks_its_rounds_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "x.csv").mkdir()
    line = _error(
        capsys, ["distil", "--checkpoint", str(CHECKPOINT), "--out", str(tmp_path / "x.pt")]
    )
    assert line == f"sumo-rl-drive: error: --out: {tmp_path / 'x.csv'} is a folder, not a file"
    line = _error(
        capsys, ["distil", "--checkpoint", str(CHECKPOINT), "--out", str(tmp_path / "y.csv")]
    )
    assert "its rounds go to" in line and "would overwrite it" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]


# --- E: evaluate replaces its results only on success -------------------------------------


class _FakeEpisodes:
    """Stands in for the episode driver (no SUMO): one trajectory row per episode; episode
    ``fail_at`` raises (as a dying SUMO would) after writing its row."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.fail_at = fail_at

    def __call__(
        self, env: Any, act: Any, seed: int, episode: int, traj: CsvLog
    ) -> tuple[pd.DataFrame, pd.DataFrame]:
        traj.write({c: seed if c == "t" else episode for c in evaluate_module.TRAJECTORY_COLUMNS})
        if episode == self.fail_at:
            raise SimulationError(f"SUMO died in episode {episode}")
        return pd.DataFrame(), pd.DataFrame()


@pytest.fixture
def fake_episodes(monkeypatch: pytest.MonkeyPatch) -> _FakeEpisodes:
    fake = _FakeEpisodes()
    monkeypatch.setattr(evaluate_module, "_run_episode", fake)
    monkeypatch.setattr(
        evaluate_module, "episode_metrics", lambda *a: {c: 1.0 for c in METRIC_COLUMNS}
    )
    return fake


def _evaluate(out: Path, seed: int = 1000) -> list[str]:
    return ["evaluate", "--policy", "keep-lane", "--scenario", str(SCENARIO), "--episodes", "2",
            "--seed", str(seed), "--out", str(out)]  # fmt: skip


def test_a_failed_evaluate_leaves_the_previous_results(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    capsys.readouterr()
    (out / output_files.PASSING_TRACK_PNG).write_bytes(b"the old report's plot")
    before = _tree(tmp_path)
    assert sorted(before) == ["eval", *(f"eval/{n}" for n in sorted(
        [*output_files.EVALUATION_OUTPUTS[:3], output_files.EVALUATION_META,
         output_files.PASSING_TRACK_PNG]))]  # fmt: skip
    fake_episodes.fail_at = 1
    line = _error(capsys, _evaluate(out, seed=2000))
    assert line == "sumo-rl-drive: error: SUMO died in episode 1"
    assert _tree(tmp_path) == before  # nothing lost, no half results, no temporary folder


def test_a_successful_evaluate_replaces_all_the_previous_files(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    (out / output_files.PASSING_TRACK_PNG).write_bytes(b"the old report's plot")
    (out / "notes.txt").write_text("mine\n", encoding="utf-8")
    assert main(_evaluate(out, seed=2000)) == 0
    capsys.readouterr()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eval"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["evaluation.csv", "evaluation.yaml", "notes.txt", "summary.csv", "trajectory.csv"]
    )  # the old plot went with the old results; other files stay
    assert pd.read_csv(out / "evaluation.csv")["seed"].tolist() == [2000, 2001]
    assert yaml.safe_load((out / "evaluation.yaml").read_text(encoding="utf-8"))["seed"] == 2000


def test_a_failed_evaluate_into_a_new_folder_creates_nothing(
    tmp_path: Path, fake_episodes: _FakeEpisodes, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_episodes.fail_at = 0
    _error(capsys, _evaluate(tmp_path / "new" / "eval"))
    assert list(tmp_path.iterdir()) == []
    fake_episodes.fail_at = None
    assert main(_evaluate(tmp_path / "new" / "eval")) == 0
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))[:2] == [
        "new",
        "new/eval",
    ]
    assert (tmp_path / "new" / "eval" / "summary.csv").is_file()


def test_a_full_disk_during_evaluate_is_one_line(
    tmp_path: Path,
    fake_episodes: _FakeEpisodes,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "eval"
    assert main(_evaluate(out)) == 0
    capsys.readouterr()
    before = _tree(tmp_path)
    real_write = CsvLog.write

    def write(self: CsvLog, row: Any) -> None:
        if self.path.name == output_files.TRAJECTORY:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(self, row)

    monkeypatch.setattr(CsvLog, "write", write)
    line = _error(capsys, _evaluate(out, seed=2000))
    assert "evaluation not written (No space left on device); the folder is as it was" in line
    assert _tree(tmp_path) == before


def test_the_results_table_skips_temporary_folders(tmp_path: Path) -> None:
    header = ["policy", "episodes"] + [f"{c}_{s}" for c in METRIC_COLUMNS for s in ("mean", "std")]
    for folder in ("sumo", ".sumo.evaluate-123-abcd"):  # the second: a killed evaluate's
        (tmp_path / "highway" / folder).mkdir(parents=True)
        row = ["sumo", "1"] + ["1.0"] * (len(header) - 2)
        (tmp_path / "highway" / folder / "summary.csv").write_text(
            ",".join(header) + "\n" + ",".join(row) + "\n", encoding="utf-8"
        )
    assert len(results_table(tmp_path).splitlines()) == 3


@pytest.mark.sumo
def test_evaluate_writes_the_same_bytes_into_a_new_and_an_old_folder(tmp_path: Path) -> None:
    """The shipped policy, 1 episode of 10 s: the files are the same whether the folder is
    new or holds an older evaluation (which they replace)."""
    raw = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    raw["network"]["file"] = str(ROOT / "networks" / "ring-r200-lefthand.net.xml")
    raw["episode"]["length_s"] = 10.0
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(raw), encoding="utf-8")
    run = "import sys; from sumo_rl_drive.cli import main; sys.exit(main(sys.argv[1:]))"

    def evaluate(out: Path, seed: int) -> None:
        args = [
            "evaluate",
            "--policy",
            "a3c",
            "--checkpoint",
            str(CHECKPOINT),
            "--scenario",
            str(scenario),
            "--episodes",
            "1",
            "--seed",
            str(seed),
            "--out",
            str(out),
        ]
        env = {**os.environ, "TMPDIR": str(tmp_path), "OMP_NUM_THREADS": "1"}
        res = subprocess.run([sys.executable, "-c", run, *args], capture_output=True, text=True,
                             env=env, timeout=300, check=False)  # fmt: skip
        assert res.returncode == 0, res.stderr

    evaluate(tmp_path / "new", 1000)
    evaluate(tmp_path / "old", 1001)
    evaluate(tmp_path / "old", 1000)
    assert _tree(tmp_path / "old") == _tree(tmp_path / "new")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


# --- F: one trainer per run folder ---------------------------------------------------------

HOLD = """
import sys, time
from pathlib import Path
from sumo_rl_drive.a3c.run_folder import locked
with locked(Path(sys.argv[1])):
    print("locked", flush=True)
    time.sleep(120)
"""


def test_a_second_trainer_on_a_locked_folder_stops_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "locked\n"
        _toy_training(monkeypatch)
        argv = ["train", "--scenario", str(SCENARIO), "--agent", str(_agent_file(tmp_path)),
                "--workers", "1", "--steps", "100", "--out", str(out), "--no-progress"]  # fmt: skip
        line = _error(capsys, argv)
        assert line == (
            f"sumo-rl-drive: error: {out}: another training run is using this folder "
            f"(pid {holder.pid})"
        )
        assert sorted(p.name for p in out.iterdir()) == [output_files.LOCK]  # the holder's
        with pytest.raises(ConfigError, match=f"another training run.*pid {holder.pid}"):
            with run_folder.locked(out):
                pass
    finally:
        holder.kill()
        holder.wait()
    with run_folder.locked(out):  # a dead holder's lock is free, its stale file no matter
        assert (out / output_files.LOCK).read_text() == f"{os.getpid()}\n"
    assert list(out.iterdir()) == []  # released and removed


def test_the_lock_is_released_on_errors(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with run_folder.locked(tmp_path):
            raise RuntimeError("boom")
    with pytest.raises(KeyboardInterrupt):
        with run_folder.locked(tmp_path):
            raise KeyboardInterrupt
    with run_folder.locked(tmp_path):
        pass
    assert list(tmp_path.iterdir()) == []


TRAIN_UNTIL_INTERRUPTED = """
import sys
from pathlib import Path
from helpers import make_toy_env
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.trainer import TrainConfig, train
agent = AgentConfig(hidden_sizes=(32, 32), report_every=500, checkpoint_every=1000)
try:
    train(TrainConfig(env_factory=make_toy_env, agent=agent, out_dir=Path(sys.argv[1]),
                      steps=10**9, workers=1))
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.slow
def test_two_trainers_on_one_fresh_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), *sys.path])}
    log = open(tmp_path / "first.log", "w")  # noqa: SIM115 (closed below)
    first = subprocess.Popen(
        [sys.executable, "-c", TRAIN_UNTIL_INTERRUPTED, str(out)], env=env, stderr=log
    )
    try:
        deadline = time.monotonic() + 120
        episodes = out / output_files.EPISODES
        while not episodes.exists() or len(episodes.read_text().splitlines()) < 3:
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline
            time.sleep(0.1)
        with pytest.raises(ConfigError) as info:
            train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, steps=100))
        assert (
            str(info.value) == f"{out}: another training run is using this folder (pid {first.pid})"
        )
        first.send_signal(signal.SIGINT)  # Ctrl-C: saves, then releases the lock
        assert first.wait(timeout=120) == 130
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
        log.close()
    assert not (out / output_files.LOCK).exists()
    ckpt = read_checkpoint(out / output_files.CHECKPOINT)
    rows = pd.read_csv(out / output_files.EPISODES)
    assert set(rows["worker"]) == {0} and rows["global_step"].is_monotonic_increasing
    assert ckpt.progress.episodes == len(rows)  # the second wrote nothing in between


# --- D: a write that fails mid-run ---------------------------------------------------------


def _failing_episode_rows(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """``episodes.csv`` rows fail with a full disk once a periodic checkpoint is on disk;
    returns the steps of the checkpoints saved."""
    saved: list[int] = []
    real_save, real_write = trainer.save_checkpoint, CsvLog.write

    def save(*args: Any, progress: Any, **kwargs: Any) -> None:
        real_save(*args, progress=progress, **kwargs)
        saved.append(progress.global_step)

    def write(self: CsvLog, row: Any) -> None:
        if self.path.name == output_files.EPISODES and any(s > 0 for s in saved):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(self, row)

    monkeypatch.setattr(trainer, "save_checkpoint", save)
    monkeypatch.setattr(CsvLog, "write", write)
    return saved


@pytest.mark.slow
def test_a_full_disk_stops_training_with_the_step_to_resume_from(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    saved = _failing_episode_rows(monkeypatch)
    with pytest.raises(TrainingError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10**6))
    message = str(info.value)
    step = read_checkpoint(tmp_path / output_files.CHECKPOINT).progress.global_step
    assert step == saved[-1] >= AGENT.checkpoint_every
    assert message == (
        f"{tmp_path / output_files.EPISODES}: cannot write (No space left on device); "
        f"training stopped, --resume will start from step {step}"
    )
    assert not (tmp_path / output_files.LOCK).exists()
    rows = pd.read_csv(tmp_path / output_files.EPISODES)
    assert len(rows) >= 1 and rows["global_step"].max() <= step  # as the checkpoint
    monkeypatch.undo()
    summary = train(
        TrainConfig(
            env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=step + 500, resume=True
        )
    )
    assert summary.global_step == step + 500 and summary.session_steps == 500
    rows = pd.read_csv(tmp_path / output_files.EPISODES)
    assert rows["episode"].tolist() == list(range(1, len(rows) + 1))  # nothing lost


@pytest.mark.slow
def test_a_full_disk_in_train_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _toy_training(monkeypatch)
    saved = _failing_episode_rows(monkeypatch)
    out = tmp_path / "run"
    argv = ["train", "--scenario", str(SCENARIO), "--agent", str(_agent_file(tmp_path)),
            "--workers", "1", "--steps", "1000000", "--out", str(out), "--no-progress"]  # fmt: skip
    line = _error(capsys, argv)
    assert line.endswith(f"--resume will start from step {saved[-1]}")
    assert "No space left on device" in line


def test_a_checkpoint_that_cannot_be_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first checkpoint (step 0, before any worker starts) fails: nothing to resume."""

    def save(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(trainer, "save_checkpoint", save)
    with pytest.raises(TrainingError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=100))
    assert str(info.value) == (
        f"{tmp_path / output_files.CHECKPOINT}: cannot write (Read-only file system); "
        "training stopped, no checkpoint was saved, so there is nothing to --resume"
    )
    assert not (tmp_path / output_files.LOCK).exists()


def test_a_config_yaml_that_cannot_be_written_on_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    agent = AGENT.model_copy(update={"hidden_sizes": (8,)})
    progress = Progress(global_step=10)
    save_checkpoint(tmp_path / output_files.CHECKPOINT, shared_models(agent, 3, 2), agent, 3, 2,
                    progress=progress, seed=0, worker_launches=(1,))  # fmt: skip
    before = _tree(tmp_path)

    def write_config(*args: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(run_folder, "write_run_config", write_config)
    with pytest.raises(TrainingError, match="--resume will start from step 10$"):
        train(
            TrainConfig(
                env_factory=make_toy_env, agent=agent, out_dir=tmp_path, steps=20, resume=True
            )
        )
    assert _tree(tmp_path) == before


# --- G: messages ---------------------------------------------------------------------------


def test_a_folder_with_a_run_says_resume(tmp_path: Path) -> None:
    (tmp_path / output_files.EPISODES).write_text("x\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        train(TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=tmp_path, steps=10))
    assert str(info.value) == (
        f"{tmp_path}: already holds a run (episodes.csv); pass --resume to continue it, "
        "or choose a new --out"
    )


def test_resume_into_a_missing_folder_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "missing"
    line = _error(capsys, _train_argv(out, "--resume"))
    assert line == f"sumo-rl-drive: error: {out}: no run to resume (no checkpoint.pt)"
    assert not out.exists()
    with pytest.raises(CheckpointError, match="no run to resume"):
        train(
            TrainConfig(env_factory=make_toy_env, agent=AGENT, out_dir=out, steps=10, resume=True)
        )
    assert not out.exists()


class _NotTensors:
    """Pickled into a "checkpoint" that ``weights_only`` loading refuses."""


def test_a_checkpoint_of_other_objects_gives_no_unsafe_advice(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "objects.pt"
    torch.save({"actor": _NotTensors()}, path)
    line = _error(
        capsys,
        [
            "evaluate",
            "--policy",
            "a3c",
            "--checkpoint",
            str(path),
            "--scenario",
            str(SCENARIO),
            "--out",
            str(tmp_path / "eval"),
        ],
    )
    assert line.startswith(f"sumo-rl-drive: error: {path}: ")
    assert "not plain tensors: Unsupported global" in line and "_NotTensors" in line
    for advice in ("weights_only", "Re-running", "trusted", "\x1b["):
        assert advice not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["objects.pt"]


def test_a_truncated_checkpoint_is_one_short_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "half.pt"
    data = CHECKPOINT.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    line = _error(
        capsys,
        [
            "evaluate",
            "--policy",
            "a3c",
            "--checkpoint",
            str(path),
            "--scenario",
            str(SCENARIO),
            "--out",
            str(tmp_path / "eval"),
        ],
    )
    assert line.startswith(f"sumo-rl-drive: error: {path}: ")
    assert line.endswith(
        "(PytorchStreamReader failed reading zip archive: failed finding central directory)"
    )


@pytest.mark.slow
def test_no_progress_prints_the_summary_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _toy_training(monkeypatch)
    out = tmp_path / "run"
    argv = ["train", "--scenario", str(SCENARIO), "--agent", str(_agent_file(tmp_path)),
            "--workers", "1", "--steps", "1000", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("a3c: 1000 global steps (1000 this session, ")
    assert lines[0].endswith(f"worker restarts; checkpoint {out / output_files.CHECKPOINT}")
    assert "TrainSummary(" not in lines[0]
    assert not (out / output_files.LOCK).exists()
