"""``train --backend ray`` on a local Ray: the same run folder as the mp backend, resume
across backends, a killed worker actor replaced. Marked ``ray``; skipped without the
extra (``pip install -e '.[ray]'``)."""

from __future__ import annotations

import csv
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from helpers import make_toy_env, toy_factory

from sumo_rl_drive.a3c.checkpoint import load_policy
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS
from sumo_rl_drive.a3c.run_stats import PROGRESS_COLUMNS
from sumo_rl_drive.a3c.trainer import TrainConfig, TrainerStatus, train
from sumo_rl_drive.cli import main

ray = pytest.importorskip("ray", reason="the Ray extra is not installed (pip install -e '.[ray]')")
pytestmark = [pytest.mark.ray, pytest.mark.slow]

AGENT = AgentConfig(hidden_sizes=(32, 32), t_max=20, report_every=500, checkpoint_every=1000)


def _rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _config(out: Path, steps: int, env_factory: Any = make_toy_env, **kw: object) -> TrainConfig:
    return TrainConfig(env_factory=env_factory, agent=AGENT, out_dir=out, steps=steps,
                       workers=2, seed=3, backend="ray", **kw)  # type: ignore[arg-type]  # fmt: skip


def test_a_ray_run_writes_the_mp_run_folder_and_resumes_on_mp(tmp_path: Path) -> None:
    summary = train(_config(tmp_path, 2000))
    assert summary.global_step == 2000
    # the workers exchanged through shared memory on this node, and left no file there
    assert not list(Path("/dev/shm").glob("sumo-rl-drive-exchange-*"))
    header, episodes = _rows(tmp_path / "episodes.csv")
    assert header == list(EPISODE_COLUMNS)
    assert [int(r["episode"]) for r in episodes] == list(range(1, len(episodes) + 1))
    assert {r["worker"] for r in episodes} <= {"0", "1"}  # one may start late and do little
    _, launches = _rows(tmp_path / "workers.csv")
    assert sorted(r["worker"] for r in launches) == ["0", "1"]
    header, progress = _rows(tmp_path / "progress.csv")
    assert header == list(PROGRESS_COLUMNS) and int(progress[-1]["global_step"]) == 2000
    _, ckpt = load_policy(tmp_path / "checkpoint.pt")
    assert ckpt.progress.global_step == 2000 and ckpt.progress.episodes == len(episodes)
    # the same folder goes on with the mp backend
    import dataclasses

    mp_config = dataclasses.replace(_config(tmp_path, 3000, resume=True), backend="mp")
    assert train(mp_config).global_step == 3000
    _, more = _rows(tmp_path / "episodes.csv")
    assert [int(r["episode"]) for r in more] == list(range(1, len(more) + 1))
    assert len(more) > len(episodes)


def test_a_killed_worker_actor_is_replaced(tmp_path: Path) -> None:
    killed: list[int] = []

    def monitor(status: TrainerStatus) -> None:
        # worker 1's pid is known once its first chunk is back; on a slow start, worker 0
        # may be far on by then: kill only while the rest of the run outlasts a replacement
        if not killed and 500 < status.global_step < 7000 and 1 in status.worker_pids:
            pid = status.worker_pids[1]
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)

    # steps of >= 1 ms: the run outlasts both actors' start and the replacement's,
    # however fast the machine
    summary = train(_config(tmp_path, 10000, toy_factory(step_s=0.001), monitor=monitor))
    assert killed and summary.worker_restarts >= 1
    assert summary.global_step == 10000
    _, episodes = _rows(tmp_path / "episodes.csv")
    assert [int(r["episode"]) for r in episodes] == list(range(1, len(episodes) + 1))


def test_backend_ray_without_a_reachable_cluster_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t0 = time.monotonic()
    code = main(["train", "--backend", "ray", "--address", "127.0.0.1:1", "--workers", "1",
                 "--steps", "10", "--out", str(tmp_path / "run")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "--address 127.0.0.1:1" in err[0]
    assert not (tmp_path / "run").exists()
    assert time.monotonic() - t0 < 120


def test_a_two_node_cluster_runs_a_worker_on_each_node(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ray.cluster_utils import Cluster

    # the nodes' workers import the toy env from tests/ (on a real cluster: the package)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in sys.path if p))

    niceness = {"worker_niceness": 0}
    cluster = Cluster(initialize_head=True,
                      head_node_args={"num_cpus": 1, "_system_config": niceness})  # fmt: skip
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        summary = train(_config(tmp_path, 1500, ray_address=cluster.address))
        assert summary.global_step == 1500
        header, rows = _rows(tmp_path / "workers.csv")
        assert header == ["worker", "launch", "node", "pid", "start_wall_s", "end_wall_s", "exit"]
        assert sorted(r["worker"] for r in rows) == ["0", "1"]
        assert len({r["node"] for r in rows}) == 2  # one CPU per node: one worker each
        assert all(r["exit"] == "ok" for r in rows)
        _, ckpt = load_policy(tmp_path / "checkpoint.pt")
        assert ckpt.progress.global_step == 1500
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
