"""Replay: seeded rollouts of the env must give the recorded values, to the bit.

Every observation (its float32 bytes), reward and float/bool/int ``info`` value (the
``items`` and ``evaluation`` entries included) of fixed rollouts is compared with
``tests/env/data/replay-<key>.npz`` by its bytes: a change of one ulp anywhere fails. This
guards refactorings of the env's Python side (observation, geometry, bridge, reward)
that must not change what the env computes.

The rollouts: ``routes/highway.yaml`` and ``routes/highway-righthand.yaml``, each in the
``"vehicle"`` and the ``"road"`` action frame, plus a SUMO-driven ego, the dense traffic
(ten cars observed) and a reward with a term on every evaluation item; 300 steps from
a fixed seed, resetting (without a seed) at every episode end. The actions cycle per
episode through seeded random ones at full scale, random ones with small lateral
components, and a lane keeper computed from the observation with seeded noise (long
episodes among the traffic: cars observed, leaders, collisions from behind).

Re-record (only when a change of the values is intended, and say so in the commit)::

    SUMO_RL_DRIVE_RECORD_REPLAY=1 python -m pytest -q tests/env/test_env_replay.py

The recording depends on SUMO's version (pinned), numpy's and the CPU's (numpy picks
SIMD kernels by CPU feature, and they round differently in the last bits). Each file
``data/replay-<key>.npz`` records where it was made (:func:`fingerprint`, ``<key>`` a
digest of it): on such a machine the comparison is to the bit; elsewhere, against the
first file, floats must agree to 1e-9 (relative and absolute), which still catches any
change of what the env computes, and the test says which mode it ran in. Re-recording
writes this machine's file; a change of the values makes the other files stale (delete
them). To add a machine kind for a refactoring, record there with the code before it.
"""

from __future__ import annotations

import hashlib
import os
import platform
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import ROUTES

from sumo_rl_drive.config_files import read_yaml_mapping
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.reward.items import ITEMS
from sumo_rl_drive.scenario import Scenario, scenario_from_dict

pytestmark = pytest.mark.sumo

DATA = Path(__file__).resolve().parent / "data"  # replay-<key>.npz, one per machine kind
RECORD = os.environ.get("SUMO_RL_DRIVE_RECORD_REPLAY") == "1"
STEPS = 300
SEED = 20240611

CASES: dict[str, dict[str, Any]] = {
    "left_vehicle": {"route": "highway.yaml", "action_frame": "vehicle"},
    "left_road": {"route": "highway.yaml", "action_frame": "road"},
    "right_vehicle": {"route": "highway-righthand.yaml", "action_frame": "vehicle"},
    "right_road": {"route": "highway-righthand.yaml", "action_frame": "road"},
    "left_sumo": {"route": "highway.yaml", "action_frame": "vehicle", "ego_driver": "sumo"},
    # ten cars observed (the cap) on most steps
    "dense_road": {"route": "highway-dense.yaml", "action_frame": "road"},
    # a reward with a term on every evaluation item, so that every item is compared
    "left_all_items": {"route": "highway.yaml", "action_frame": "vehicle", "all_items": True},
}


# items that are inf when there is no such car
INF_ITEMS = ("leader_gap_m", "time_headway_s", "min_ttc_s", "rear_ttc_s", "rear_closing_lateral_m")


def _all_items_scenario(route: str) -> Scenario:
    """The scenario file with its reward replaced by one term per evaluation item: a wide
    ``target`` at 0, or for items that may be inf a ``lower_threshold`` (1 at inf), so
    that the product stays well above 0 and keeps its bits."""
    path = ROUTES / route
    raw = read_yaml_mapping(path, "scenario")
    wide_target = {"function": "target", "params": {"o": 0.0, "alpha": 1e6}}
    threshold = {"function": "lower_threshold", "params": {"tau": 50.0, "alpha": 1e4}}
    raw["reward"] = {
        "name": "all-items",
        "terms": [
            {"item": name, **(threshold if name in INF_ITEMS else wide_target)} for name in ITEMS
        ],
    }
    return scenario_from_dict(raw, source=path)


# info entries by kind; "items" and "evaluation" are flattened to "items.<name>" etc.
INFO_KEYS = (
    "speed_kmh",
    "lane_offset",
    "lane_index",
    "collision",
    "offroad",
    "sim_time_s",
    "ring_s",
    "heading_error",
    "leader_gap_m",
    "edge_margin_m",
    "accel_x",
    "accel_y",
    "reward_tmp",
)


def _action(kind: int, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The action of one episode's kind: 0 random, 1 random with a small lateral part,
    2 a lane keeper on the observation (p to -0.5, heading error to 0) with noise."""
    noise = rng.uniform(-1.0, 1.0, size=2)
    if kind == 0:
        act = noise
    elif kind == 1:
        act = noise * np.array([1.0, 0.1])
    else:
        # obs[3] is p (+ towards the passing side), obs[0] the heading error / 0.1 rad;
        # a positive lateral action steers towards the traveling side (p decreasing).
        u_y = 2.0 * (float(obs[3]) + 0.5) + 0.3 * float(obs[0])
        act = np.array([0.3 * noise[0] + 0.1, u_y + 0.05 * noise[1]])
    return act.astype(np.float32)


def _flat_info(info: dict[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for key in INFO_KEYS:
        value = info[key]
        assert isinstance(value, (bool, int, float)), (key, type(value))
        out[key] = float(value)
    for group in ("items", "evaluation"):
        for name, value in info[group].items():
            assert isinstance(value, float), (group, name, type(value))
            out[f"{group}.{name}"] = value
    return out


def rollout(case: str) -> dict[str, np.ndarray]:
    """The case's arrays: ``obs`` (float32, one row per reset and step), ``reward``,
    ``terminated``, ``truncated``, ``is_reset`` (per row) and one float64 column per info
    entry."""
    spec = CASES[case]
    route = spec["route"]
    env = HighwayCruiseEnv(
        _all_items_scenario(route) if spec.get("all_items") else ROUTES / route,
        action_frame=spec["action_frame"],
        ego_driver=spec.get("ego_driver", "policy"),
    )
    rng = np.random.default_rng(SEED)
    rows: list[tuple[np.ndarray, float, bool, bool, bool, dict[str, float]]] = []
    try:
        obs, info = env.reset(seed=SEED)
        rows.append((obs, 0.0, False, False, True, _flat_info(info)))
        episode = 0
        for _ in range(STEPS):
            obs, reward, term, trunc, info = env.step(_action(episode % 3, obs, rng))
            assert type(reward) is float and obs.dtype == np.float32
            rows.append((obs, reward, term, trunc, False, _flat_info(info)))
            if term or trunc:
                episode += 1
                obs, info = env.reset()
                rows.append((obs, 0.0, False, False, True, _flat_info(info)))
    finally:
        env.close()
    keys = list(rows[0][5])
    assert all(list(r[5]) == keys for r in rows), "info keys changed within the rollout"
    out = {
        "obs": np.stack([r[0] for r in rows]),
        "reward": np.array([r[1] for r in rows], dtype=np.float64),
        "terminated": np.array([r[2] for r in rows]),
        "truncated": np.array([r[3] for r in rows]),
        "is_reset": np.array([r[4] for r in rows]),
        "info_keys": np.array(keys),
    }
    for key in keys:
        out[f"info.{key}"] = np.array([r[5][key] for r in rows], dtype=np.float64)
    return out


def fingerprint() -> str:
    """numpy's version, the machine and the CPU features numpy dispatches on."""
    from numpy._core._multiarray_umath import __cpu_features__

    features = ",".join(sorted(k for k, on in __cpu_features__.items() if on))
    return f"numpy {np.__version__} {platform.machine()} {features}"


def _recording_path(where: str) -> Path:
    """The recording file of the machine kind ``where`` (a :func:`fingerprint`)."""
    return DATA / f"replay-{hashlib.sha256(where.encode()).hexdigest()[:12]}.npz"


def test_each_recording_is_named_by_its_fingerprint() -> None:
    paths = sorted(DATA.glob("replay-*.npz"))
    assert paths, f"no recording in {DATA}"
    for path in paths:
        with np.load(path) as f:
            assert path == _recording_path(str(f["fingerprint"])), path.name


def _close(got: np.ndarray, want: np.ndarray) -> bool:
    if got.dtype.kind not in "fc":
        return bool(np.array_equal(got, want))
    return bool(np.allclose(got, want, rtol=1e-9, atol=1e-9, equal_nan=True))


def _first_difference(name: str, got: np.ndarray, want: np.ndarray) -> str:
    if got.shape != want.shape or got.dtype != want.dtype:
        return f"{name}: shape/dtype {got.shape} {got.dtype} != recorded {want.shape} {want.dtype}"
    if got.dtype.kind in "fc":
        bits = f"u{got.dtype.itemsize}"
        diff = np.flatnonzero(got.view(bits).ravel() != want.view(bits).ravel())
    else:
        diff = np.flatnonzero(got.ravel() != want.ravel())
    k = int(diff[0])
    return (
        f"{name}: {diff.size} value(s) differ, first at flat index {k} "
        f"(row {np.unravel_index(k, got.shape)[0]}): got {got.ravel()[k]!r}, "
        f"recorded {want.ravel()[k]!r}"
    )


@pytest.mark.skipif(not RECORD, reason="set SUMO_RL_DRIVE_RECORD_REPLAY=1 to re-record")
def test_record_replay() -> None:
    arrays = {f"{case}/{k}": v for case in CASES for k, v in rollout(case).items()}
    arrays["fingerprint"] = np.array(fingerprint())
    DATA.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(_recording_path(fingerprint()), **arrays)


@pytest.mark.skipif(RECORD, reason="re-recording")
@pytest.mark.parametrize("case", list(CASES))
def test_replay_matches_the_recording_bit_for_bit(case: str) -> None:
    here = _recording_path(fingerprint())
    path = here if here.exists() else sorted(DATA.glob("replay-*.npz"))[0]
    with np.load(path) as f:
        want = {k.split("/", 1)[1]: f[k] for k in f.files if k.startswith(f"{case}/")}
        recorded_on = str(f["fingerprint"])
    got = rollout(case)
    assert sorted(got) == sorted(want), "recorded arrays differ from the rollout's"
    to_the_bit = recorded_on == fingerprint()
    bad = [
        _first_difference(name, got[name], want[name])
        for name in sorted(got)
        if got[name].shape != want[name].shape
        or got[name].dtype != want[name].dtype
        or (
            got[name].tobytes() != want[name].tobytes()
            if to_the_bit
            else not _close(got[name], want[name])
        )
    ]
    mode = "to the bit" if to_the_bit else f"to 1e-9 (recorded on: {recorded_on})"
    assert not bad, f"compared {mode}:\n" + "\n".join(bad)
