"""``sumo-rl-drive evaluate``: score a policy or a baseline, headless and seeded.

Episode ``k`` uses seed ``seed + k`` for every policy, so all four policies meet the
same traffic. Writes ``evaluation.csv`` (one row per episode), ``summary.csv`` (mean and
std per metric) and ``trajectory.csv`` (the ego and every car within 200 m, each step).
"""

from __future__ import annotations

import argparse
import math
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.checkpoint import Checkpoint, load_policy
from sumo_rl_drive.a3c.update import one_torch_thread
from sumo_rl_drive.builtin import DEFAULT_CHECKPOINT, resolve_checkpoint, resolve_scenario
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import EgoDriver
from sumo_rl_drive.errors import ConfigError, SumoRlDriveError
from sumo_rl_drive.evaluation.metrics import METRIC_COLUMNS, episode_metrics
from sumo_rl_drive.policies.cruise import CruiseDriver
from sumo_rl_drive.policies.curve_speed import RACING_LINE_P, CurveSpeedDriver
from sumo_rl_drive.policies.guard import CutInGuard
from sumo_rl_drive.policies.keep_lane import LaneKeepingDriver
from sumo_rl_drive.policies.trained import policy_env
from sumo_rl_drive.report.csv_log import CsvLog
from sumo_rl_drive.scenario import Scenario, load_scenario
from sumo_rl_drive.seeds import check_seed
from sumo_rl_drive.sim.cars import CAR_LENGTH_M, centre_of
from sumo_rl_drive.units import KMH_PER_MS

POLICIES = ("a3c", "sumo", "keep-lane", "cruise", "curve-speed", "racing-line", "random")
EVALUATION_COLUMNS = ["policy", "episode", "seed", *METRIC_COLUMNS]
TRAJECTORY_COLUMNS = [
    "episode",
    "t",
    "vehicle",
    "is_ego",
    "ring_s",
    "lateral_m",
    "x",
    "y",
    "speed_kmh",
    "lane",
]

CAR_COLUMNS = ["t", "vehicle", "ring_s", "lane", "speed", "desired"]
"""The per-step car table :func:`episode_metrics` reads."""

ActFn = Callable[[np.ndarray, HighwayCruiseEnv], np.ndarray]
"""``act(obs, env) -> action``: a policy or baseline as evaluation drives it."""


def make_actor(
    policy: str, checkpoint: str | Path | None, seed: int
) -> tuple[ActFn, Checkpoint | None]:
    """A function (obs, env) -> action for one of :data:`POLICIES`, and the checkpoint it
    acts from (``a3c``: ``checkpoint``, a file or a shipped name, by default the shipped
    policy; its env settings build the env), else ``None``."""
    if policy == "a3c":
        actor, ckpt = load_policy(resolve_checkpoint(checkpoint or DEFAULT_CHECKPOINT))
        return (lambda obs, env: actor.act(obs, deterministic=True)), ckpt
    if policy == "keep-lane":
        driver = LaneKeepingDriver(lane=0, desired_speed_kmh=110.0)
        return (lambda obs, env: driver.act(env)), None
    if policy == "cruise":
        cruise = CruiseDriver()
        return (lambda obs, env: cruise.act(env)), None
    if policy == "curve-speed":
        curve_speed = CurveSpeedDriver()
        return (lambda obs, env: curve_speed.act(env)), None
    if policy == "racing-line":
        racing = CurveSpeedDriver(line_p=RACING_LINE_P)
        return (lambda obs, env: racing.act(env)), None
    if policy == "random":
        rng = np.random.default_rng(seed)
        return (lambda obs, env: rng.uniform(-1.0, 1.0, size=2).astype(np.float32)), None
    if policy == "sumo":  # SUMO drives; the actions are ignored
        return (lambda obs, env: np.zeros(2, dtype=np.float32)), None
    raise ConfigError(f"--policy: {policy!r} unknown; allowed: {', '.join(POLICIES)}")


def evaluate(
    policy: str,
    scenario_file: str | Path,
    episodes: int,
    seed: int,
    out_dir: Path,
    checkpoint: str | Path | None = None,
    length_s: float | None = None,
    guard: bool = False,
) -> pd.DataFrame:
    """Run ``episodes`` episodes and write the CSVs; returns the per-episode table.

    ``scenario_file`` and ``checkpoint`` are files or shipped names
    (:mod:`sumo_rl_drive.builtin`); ``a3c`` without a checkpoint drives the shipped policy.

    ``length_s`` replaces the scenario's episode length (e.g. many short episodes to
    measure how policies handle the starts). ``guard`` puts a :class:`CutInGuard` between
    the policy and the env; the tables then name the policy ``POLICY+guard``.

    The files are written into a temporary folder beside ``out_dir`` and replace the
    previous evaluation's (:data:`~sumo_rl_drive.output_files.EVALUATION_OUTPUTS` and
    ``evaluation.yaml``) only once all of them are complete: a failed evaluation leaves
    the folder as it was.
    """
    if episodes < 1:
        raise ConfigError(f"--episodes: {episodes} must be >= 1")
    check_seed(seed, "--seed", last=seed + episodes - 1)
    if guard and policy == "sumo":
        raise ConfigError("--guard: SUMO drives the ego itself with --policy sumo")
    output_files.check_output_dir(out_dir, "--out", create=False)
    scenario_file = resolve_scenario(scenario_file)
    sc = load_scenario(scenario_file)
    if policy == "racing-line" and not sc.circuit:
        raise ConfigError(
            f"--policy racing-line: {scenario_file} is not a circuit (circuit: true): the line "
            "crosses both lanes of a highway"
        )
    if length_s is not None:
        if not (math.isfinite(length_s) and sc.episode.step_length_s <= length_s <= 1e6):
            raise ConfigError(
                f"--length-s: {length_s} must be in [{sc.episode.step_length_s}, 1e6] [s]"
            )
        sc = sc.with_length(length_s)
    with one_torch_thread():  # one observation per step: more threads only contend
        return _evaluate(policy, scenario_file, sc, episodes, seed, out_dir, checkpoint, guard)


def _evaluate(
    policy: str,
    scenario_file: str | Path,
    sc: Scenario,
    episodes: int,
    seed: int,
    out_dir: Path,
    checkpoint: str | Path | None,
    guard: bool,
) -> pd.DataFrame:
    act, ckpt = make_actor(policy, checkpoint, seed)
    cut_in_guard = CutInGuard() if guard else None
    label = f"{policy}+guard" if guard else policy
    driver: EgoDriver = "sumo" if policy == "sumo" else "policy"
    env = policy_env(ckpt, sc, driver) if ckpt else HighwayCruiseEnv(sc, ego_driver=driver)
    recorded = ckpt.path if ckpt is not None else checkpoint  # the file acted from
    rows = []
    try:
        with _replacing(out_dir) as new_dir:
            with (
                CsvLog(new_dir / output_files.EVALUATION, EVALUATION_COLUMNS) as ev_log,
                CsvLog(new_dir / output_files.TRAJECTORY, TRAJECTORY_COLUMNS) as traj_log,
            ):
                for k in range(episodes):
                    if policy == "random":  # episode k's actions depend only on seed + k
                        act, _ = make_actor(policy, None, seed + k)
                    guarded = _guarded(act, cut_in_guard)
                    ego, cars = _run_episode(env, guarded, seed + k, k, traj_log)
                    row = {"policy": label, "episode": k, "seed": seed + k}
                    half_lengths = (env.params.length + CAR_LENGTH_M) / 2
                    row.update(
                        episode_metrics(
                            ego, cars, env.dt, env.geometry.length, half_lengths, sc.circuit
                        )
                    )
                    ev_log.write(row)
                    rows.append(row)
            meta = {
                "policy": label,
                "guard_override_steps": cut_in_guard.overrides if cut_in_guard else None,
                "checkpoint": str(recorded) if recorded else None,
                "action_frame": env.action_frame,
                "lane_choice_band": env.lane_choice_band,
                **env.observation_settings.record(),
                "scenario": str(Path(scenario_file).resolve()),
                "network": str(sc.network_path),
                "ring_length_m": env.geometry.length,
                "circuit": sc.circuit,
                "episodes": episodes,
                "episode_length_s": sc.episode.length_s,
                "seed": seed,
            }
            (new_dir / output_files.EVALUATION_META).write_text(
                yaml.safe_dump(meta, sort_keys=False), encoding="utf-8"
            )
            table = pd.DataFrame(rows, columns=EVALUATION_COLUMNS)
            summarize(table).to_csv(new_dir / output_files.SUMMARY, index=False)
    finally:
        env.close()
    return table


REPLACED = (*output_files.EVALUATION_OUTPUTS, output_files.EVALUATION_META)
"""What a new evaluation replaces in its folder: its files and the old report's PNGs."""


@contextmanager
def _replacing(out_dir: Path) -> Iterator[Path]:
    """A new, empty temporary folder beside ``out_dir`` to write an evaluation into; when
    the block succeeds, its files replace :data:`REPLACED` in ``out_dir`` (created if
    missing). The temporary folder is removed in any case."""
    target = out_dir.absolute()
    base = target.parent
    while not base.exists():  # the nearest existing parent: same file system as the target
        base = base.parent
    tag = f"{os.getpid()}-{secrets.token_hex(4)}"
    tmp = base / f".{target.name}.evaluate-{tag}"
    try:
        try:
            tmp.mkdir()
        except OSError:
            if not target.is_dir():
                raise
            tmp = target / f".evaluate-{tag}"  # the parent is read-only, the folder is not
            tmp.mkdir()
        yield tmp
        _swap_in(tmp, target)
    except OSError as exc:  # e.g. the disk filled up: one line, the old files stay
        where = f"{exc.filename}: " if exc.filename else ""
        raise SumoRlDriveError(
            f"--out: {out_dir}: evaluation not written ({where}{output_files.os_reason(exc)}); "
            "the folder is as it was"
        ) from exc
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _swap_in(tmp: Path, target: Path) -> None:
    """Move the files of ``tmp`` into ``target``: the old ones of :data:`REPLACED` first
    move aside (and back if a move fails), then the new ones in, then the old are deleted."""
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            tmp.rename(target)  # the folder appears whole
            return
        except OSError:
            if not target.is_dir():  # else someone created it meanwhile: swap the files
                raise
    new = [name for name in REPLACED if (tmp / name).exists()]
    old_dir = tmp / ".old"
    old_dir.mkdir()
    old = [name for name in REPLACED if (target / name).exists()]
    moved_in: list[str] = []
    try:
        for name in old:
            os.replace(target / name, old_dir / name)
        for name in new:
            os.replace(tmp / name, target / name)
            moved_in.append(name)
    except OSError:
        for name in moved_in:
            (target / name).unlink(missing_ok=True)
        for name in old:
            if (old_dir / name).exists():
                os.replace(old_dir / name, target / name)
        raise


def _guarded(act: ActFn, guard: CutInGuard | None) -> ActFn:
    """``act`` with its actions passed through ``guard`` (if any)."""
    if guard is None:
        return act
    return lambda obs, env: guard.filter(act(obs, env), env)


def _run_episode(
    env: HighwayCruiseEnv, act: ActFn, seed: int, episode: int, traj: CsvLog
) -> tuple[pd.DataFrame, pd.DataFrame]:
    obs, info = env.reset(seed=seed)
    ego_rows: list[dict[str, Any]] = []
    car_rows: list[dict[str, Any]] = []
    last_s: dict[str, float] = {}  # ring coordinate of each car at its last step
    g = env.geometry
    assert env.plan is not None  # reset() planned the episode
    desired = env.plan.lane_speeds  # each lane's cruising speed this episode [m/s]
    while True:
        obs, reward, term, trunc, info = env.step(act(obs, env))
        st = env.ego.state
        t = info["sim_time_s"]
        ego_rows.append(
            {
                "t": t,
                "reward": reward,
                "speed_kmh": info["speed_kmh"],
                "lane": info["lane_index"],
                "lane_offset": info["lane_offset"],
                "leader_gap_m": info["leader_gap_m"],
                "accel": st.accel,
                "collision": info["collision"],
                "offroad": info["offroad"],
                "ring_s": info["ring_s"],
            }
        )
        traj.write(
            {
                "episode": episode,
                "t": t,
                "vehicle": "ego",
                "is_ego": 1,
                "ring_s": round(info["ring_s"], 3),
                # near the env's own projection, so a local search (same answer)
                "lateral_m": round(g.project(st.x, st.y, info["ring_s"]).d, 3),
                "x": round(st.x, 3),
                "y": round(st.y, 3),
                "speed_kmh": round(info["speed_kmh"], 3),
                "lane": info["lane_index"],
            }
        )
        for vid, car in env.nearby_cars.items():
            cx, cy = centre_of(car.x, car.y, car.heading)
            pr = g.project(cx, cy, last_s.get(vid))  # a car moves a few metres a step
            last_s[vid] = pr.s
            car_rows.append(
                {
                    "t": t,
                    "vehicle": vid,
                    "ring_s": pr.s,
                    "lane": car.lane,
                    "speed": car.speed,
                    "desired": desired[car.lane],
                }
            )
            traj.write(
                {
                    "episode": episode,
                    "t": t,
                    "vehicle": vid,
                    "is_ego": 0,
                    "ring_s": round(pr.s, 3),
                    "lateral_m": round(pr.d, 3),
                    "x": round(cx, 3),
                    "y": round(cy, 3),
                    "speed_kmh": round(car.speed * KMH_PER_MS, 3),
                    "lane": car.lane,
                }
            )
        if term or trunc:
            break
    cars = pd.DataFrame(car_rows, columns=CAR_COLUMNS)
    return pd.DataFrame(ego_rows), cars


def summarize(table: pd.DataFrame) -> pd.DataFrame:
    """Mean and std of each metric per policy (one row per policy)."""
    out = []
    for policy, g in table.groupby("policy", sort=False):
        row: dict[str, Any] = {"policy": policy, "episodes": len(g)}
        for col in METRIC_COLUMNS:
            vals = pd.to_numeric(g[col], errors="coerce")
            row[f"{col}_mean"] = vals.mean()
            row[f"{col}_std"] = vals.std(ddof=0)
        out.append(row)
    return pd.DataFrame(out)


def format_summary(summary: pd.DataFrame) -> str:
    """The summary as a text table, ``mean ± std`` per metric."""
    lines = []
    for _, r in summary.iterrows():
        lines.append(f"policy {r['policy']} ({r['episodes']} episodes)")
        for col in METRIC_COLUMNS:
            lines.append(f"  {col:22s} {r[f'{col}_mean']:10.3f} ± {r[f'{col}_std']:.3f}")
    return "\n".join(lines)


def run_evaluation_cli(a: argparse.Namespace) -> int:
    """The ``evaluate`` command."""
    out = Path(a.out)
    evaluate(a.policy, a.scenario, a.episodes, a.seed, out, a.checkpoint, a.length_s, a.guard)
    print(format_summary(pd.read_csv(out / output_files.SUMMARY)))
    written = (output_files.EVALUATION, output_files.SUMMARY, output_files.TRAJECTORY)
    print(f"wrote {', '.join(str(out / name) for name in written)}")
    return 0
