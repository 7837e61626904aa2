"""``sumo-rl-drive evaluate`` and ``report`` end to end on 10 s episodes.

SUMO runs happen in subprocesses (libsumo holds one simulation per process), each once
per module; the argument errors are checked in-process, as they stop before SUMO starts.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from sumo_rl_drive.cli import main
from sumo_rl_drive.evaluation.evaluate import make_actor

ROOT = Path(__file__).resolve().parents[2]
NET = ROOT / "networks" / "ring-r200-lefthand.net.xml"
EPISODE_S = 10.0  # [s]
DT = 0.1  # [s]
EVALUATION_HEADER = (
    "policy,episode,seed,sim_time_s,return,collisions,collisions_per_1000s,offroad,"
    "mean_speed_kmh,traveling_lane_share,lane_changes,overtakes,lane_change_gap_m,mean_abs_jerk,"
    "min_headway_s,min_ttc_s,held_up_veh_s,laps,best_lap_s,mean_lap_s"
)
TRAJECTORY_HEADER = "episode,t,vehicle,is_ego,ring_s,lateral_m,x,y,speed_kmh,lane"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
RUN = "import sys; from sumo_rl_drive.cli import main; sys.exit(main(sys.argv[1:]))"


def cli(*args: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    """``sumo-rl-drive ARGS`` in a fresh process, temp files below ``tmp``."""
    env = {**os.environ, "TMPDIR": str(tmp), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", RUN, *args], capture_output=True, text=True,
                          env=env, timeout=300, check=False)  # fmt: skip


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("evaluate")


@pytest.fixture(scope="module")
def scenario(work: Path) -> Path:
    """``routes/highway.yaml`` with 10 s episodes and an absolute network path."""
    raw = yaml.safe_load((ROOT / "routes" / "highway.yaml").read_text(encoding="utf-8"))
    raw["network"]["file"] = str(NET)
    raw["episode"]["length_s"] = EPISODE_S
    path = work / "short.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


_RESULTS: dict[str, tuple[subprocess.CompletedProcess[str], Path]] = {}


def evaluated(
    policy: str, work: Path, scenario: Path, tag: str = ""
) -> tuple[subprocess.CompletedProcess[str], Path]:
    """Run (once per module and tag) a 2-episode evaluation of ``policy``."""
    key = policy + tag
    if key not in _RESULTS:
        out = work / f"out-{key}"
        tmp = work / f"tmp-{key}"
        tmp.mkdir()
        res = cli("evaluate", "--policy", policy, "--scenario", str(scenario), "--episodes", "2",
                  "--out", str(out), tmp=tmp)  # fmt: skip
        _RESULTS[key] = (res, out)
    return _RESULTS[key]


def header(path: Path) -> str:
    with open(path, encoding="utf-8") as f:
        return f.readline().rstrip("\n")


@pytest.mark.sumo
@pytest.mark.parametrize("policy", ["keep-lane", "cruise", "random", "sumo"])
def test_evaluate_writes_the_tables(policy: str, work: Path, scenario: Path) -> None:
    res, out = evaluated(policy, work, scenario)
    assert res.returncode == 0, res.stderr
    assert f"wrote {out / 'evaluation.csv'}" in res.stdout

    assert header(out / "evaluation.csv") == EVALUATION_HEADER
    ev = pd.read_csv(out / "evaluation.csv")
    assert len(ev) == 2
    assert ev["policy"].tolist() == [policy, policy]
    assert ev["episode"].tolist() == [0, 1]
    assert ev["seed"].tolist() == [1000, 1001]  # the default --seed, + episode
    assert (ev["sim_time_s"] <= EPISODE_S + 1e-9).all()
    assert (ev["sim_time_s"] > 0).all()
    ended_early = (ev["collisions"] > 0) | (ev["offroad"] > 0)
    full = ev.loc[~ended_early, "sim_time_s"].tolist()
    assert full == pytest.approx([EPISODE_S] * len(full))

    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 1
    assert summary["policy"].iloc[0] == policy
    assert summary["episodes"].iloc[0] == 2
    for col in ("return", "mean_speed_kmh", "traveling_lane_share", "lane_changes"):
        assert summary[f"{col}_mean"].iloc[0] == pytest.approx(ev[col].mean())

    assert header(out / "trajectory.csv") == TRAJECTORY_HEADER
    traj = pd.read_csv(out / "trajectory.csv")
    assert sorted(traj["episode"].unique()) == [0, 1]
    for k, row in ev.iterrows():
        ego = traj[(traj["episode"] == k) & (traj["is_ego"] == 1)]
        steps = round(row["sim_time_s"] / DT)
        assert ego["t"].tolist() == pytest.approx([DT * (i + 1) for i in range(steps)])
        assert (ego["vehicle"] == "ego").all()
        assert ego["lane"].isin([0, 1]).all()
        assert ego["speed_kmh"].mean() == pytest.approx(row["mean_speed_kmh"], abs=1e-2)
        assert (ego["lane"] == 0).mean() == pytest.approx(row["traveling_lane_share"])
    cars = traj[traj["is_ego"] == 0]
    assert not cars.empty and (cars["vehicle"] != "ego").all()

    meta = yaml.safe_load((out / "evaluation.yaml").read_text(encoding="utf-8"))
    assert meta["policy"] == policy and meta["episodes"] == 2 and meta["seed"] == 1000
    assert Path(meta["network"]) == NET.resolve()
    assert meta["ring_length_m"] == pytest.approx(1770.0, abs=1.0)


@pytest.mark.sumo
def test_keep_lane_never_leaves_the_traveling_lane(work: Path, scenario: Path) -> None:
    res, out = evaluated("keep-lane", work, scenario)
    assert res.returncode == 0, res.stderr
    ev = pd.read_csv(out / "evaluation.csv")
    assert (ev["lane_changes"] == 0).all()
    assert (ev["traveling_lane_share"] == 1.0).all()
    assert (ev["overtakes"] == 0).all()
    assert (ev["collisions"] == 0).all() and (ev["offroad"] == 0).all()
    assert ev["lane_change_gap_m"].isna().all()


@pytest.mark.sumo
def test_the_same_seed_gives_the_same_evaluation(work: Path, scenario: Path) -> None:
    first, out1 = evaluated("keep-lane", work, scenario)
    again, out2 = evaluated("keep-lane", work, scenario, tag="-again")
    assert first.returncode == again.returncode == 0, again.stderr
    assert (out1 / "evaluation.csv").read_bytes() == (out2 / "evaluation.csv").read_bytes()
    assert (out1 / "trajectory.csv").read_bytes() == (out2 / "trajectory.csv").read_bytes()


@pytest.mark.sumo
def test_report_of_the_sumo_evaluation_draws_the_passing_track(work: Path, scenario: Path) -> None:
    res, out = evaluated("sumo", work, scenario)
    assert res.returncode == 0, res.stderr
    assert pd.read_csv(out / "evaluation.csv")["lane_changes"].sum() > 0  # SUMO overtakes
    rep = cli("report", str(out), tmp=work)
    assert rep.returncode == 0, rep.stderr
    png = out / "passing_track.png"
    assert str(png) in rep.stdout.splitlines()
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert png.stat().st_size > 5000


@pytest.mark.sumo
def test_report_of_an_evaluation_without_lane_changes(work: Path, scenario: Path) -> None:
    res, out = evaluated("keep-lane", work, scenario)
    assert res.returncode == 0, res.stderr
    rep = cli("report", str(out), tmp=work)
    assert rep.returncode == 0, rep.stderr
    assert "never changed to the passing lane" in rep.stdout
    assert not (out / "passing_track.png").exists()


# ---------------------------------------------------------------- argument errors
def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sumo-rl-drive: error: ")
    return lines[0]


def test_a3c_defaults_to_the_shipped_checkpoint() -> None:
    """``evaluate --policy a3c`` without ``--checkpoint`` drives the shipped policy (the
    end-to-end run is in tests/test_install.py)."""
    _, ckpt = make_actor("a3c", None, seed=0)
    assert ckpt is not None
    assert ckpt.path == ROOT / "agents" / "highway-a3c.pt"
    _, named = make_actor("a3c", "highway-a3c", seed=0)
    assert named is not None and named.path == ckpt.path


def test_a3c_unknown_checkpoint_name(
    tmp_path: Path, scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["evaluate", "--policy", "a3c", "--checkpoint", "nope", "--scenario",
               str(scenario), "--out", str(out)])  # fmt: skip
    assert rc == 2
    line = _error_line(capsys)
    assert "nope: no shipped checkpoint" in line and "highway-a3c" in line
    assert not out.exists()


def test_a3c_corrupt_checkpoint(
    tmp_path: Path, scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ckpt = tmp_path / "checkpoint.pt"
    ckpt.write_bytes(b"not a torch file\n" * 10)
    out = tmp_path / "out"
    rc = main(["evaluate", "--policy", "a3c", "--checkpoint", str(ckpt), "--scenario",
               str(scenario), "--out", str(out)])  # fmt: skip
    assert rc == 2
    assert str(ckpt) in _error_line(capsys)
    assert not out.exists()


def test_a3c_missing_checkpoint(
    tmp_path: Path, scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["evaluate", "--policy", "a3c", "--checkpoint", str(tmp_path / "nope.pt"),
               "--scenario", str(scenario), "--out", str(tmp_path / "out")])  # fmt: skip
    assert rc == 2
    assert "nope.pt" in _error_line(capsys)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--episodes", "0"),
        ("--episodes", "-3"),
        ("--length-s", "0"),
        ("--length-s", "nan"),
        ("--length-s", "0.05"),  # shorter than one 0.1 s step
    ],
)
def test_bad_numbers_stop_before_anything_is_written(
    option: str, value: str, tmp_path: Path, scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["evaluate", "--policy", "keep-lane", option, value, "--scenario",
               str(scenario), "--out", str(out)])  # fmt: skip
    assert rc == 2
    assert option in _error_line(capsys)
    assert not out.exists()


@pytest.mark.sumo
def test_length_replaces_the_scenario_episode_length(work: Path, scenario: Path) -> None:
    out, tmp = work / "out-short", work / "tmp-short"
    tmp.mkdir()
    res = cli("evaluate", "--policy", "keep-lane", "--scenario", str(scenario), "--episodes",
              "1", "--length-s", "3", "--out", str(out), tmp=tmp)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert pd.read_csv(out / "evaluation.csv")["sim_time_s"].tolist() == pytest.approx([3.0])
    meta = yaml.safe_load((out / "evaluation.yaml").read_text(encoding="utf-8"))
    assert meta["episode_length_s"] == 3.0


def test_guard_needs_a_policy_that_drives(
    tmp_path: Path, scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["evaluate", "--policy", "sumo", "--guard", "--scenario", str(scenario),
               "--out", str(tmp_path / "out")])  # fmt: skip
    assert rc == 2
    assert "--guard" in _error_line(capsys)


@pytest.mark.sumo
def test_guarded_policy_is_reported_as_such(work: Path, scenario: Path) -> None:
    out, tmp = work / "out-guard", work / "tmp-guard"
    tmp.mkdir()
    res = cli("evaluate", "--policy", "random", "--guard", "--scenario", str(scenario),
              "--episodes", "2", "--out", str(out), tmp=tmp)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert set(pd.read_csv(out / "evaluation.csv")["policy"]) == {"random+guard"}
    meta = yaml.safe_load((out / "evaluation.yaml").read_text(encoding="utf-8"))
    assert meta["policy"] == "random+guard" and meta["guard_override_steps"] >= 0


def test_report_of_an_empty_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "trajectory.csv" in _error_line(capsys)
