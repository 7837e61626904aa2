"""``sumo-rl-drive bench``: env speed as a ratio to raw SUMO, measured in one run.

Machines are noisy, so every figure is printed next to a baseline measured in the same
process a moment before: raw SUMO (``simulationStep`` only, same network and traffic),
then the env with random actions, their ratio, and the reset time; and the libsumo floor,
the env's own ego poses replayed through the calls every co-simulation step must make
(write the pose, step, read the subscription), which bounds what the env can reach.
``--rounds N`` repeats the sequence and prints the medians (a burst of other work on the
machine moves one round's ratio, not the median of several).
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sumo_rl_drive.builtin import resolve_agent, resolve_checkpoint, resolve_scenario
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.scenario import load_scenario
from sumo_rl_drive.seeds import check_seed

if TYPE_CHECKING:
    from sumo_rl_drive.a3c.backend import BackendName


def measure_env(
    scenario_file: str | Path, steps: int, seed: int, rounds: int = 1
) -> dict[str, Any]:
    """Raw SUMO steps/s, env steps/s (random actions), their ratio, reset time, and the
    floor: the env's own ego poses replayed through the bridge's libsumo calls alone.
    ``scenario_file``: a file or a shipped name (:mod:`sumo_rl_drive.builtin`).

    ``rounds``: the whole sequence runs that many times (the same seed: the same work each
    time) and each figure is the median over the rounds, a ratio the median of the rounds'
    own; with ``rounds > 1`` each rate and ratio also has its rounds' values as a list
    under its key + ``_rounds``."""
    _check_counts(steps, seed, rounds)
    sc = load_scenario(resolve_scenario(scenario_file))
    env = HighwayCruiseEnv(sc)
    try:
        per_round = [_env_round(env, steps, seed) for _ in range(rounds)]
    finally:
        env.close()
    for r in per_round:
        r["env_over_raw"] = r["env_steps_per_s"] / r["raw_sumo_steps_per_s"]
        r["floor_over_raw"] = r["libsumo_floor_steps_per_s"] / r["raw_sumo_steps_per_s"]
        r["env_over_floor"] = r["env_steps_per_s"] / r["libsumo_floor_steps_per_s"]
    out: dict[str, Any] = {"scenario": str(scenario_file), "cars": per_round[0]["cars"]}
    for key, digits in _ENV_FIGURES.items():
        values = [round(r[key], digits) for r in per_round]
        out[key] = round(statistics.median(r[key] for r in per_round), digits)
        if rounds > 1:
            out[f"{key}_rounds"] = values
    out["resets"] = per_round[0]["resets"]  # per round (the same in each: the same seed)
    reset_time = sum(r["reset_s"] for r in per_round)
    out["reset_ms"] = round(1000 * reset_time / max(sum(r["resets"] for r in per_round), 1), 2)
    out["rounds"] = rounds
    return out


_ENV_FIGURES = {  # the rates and ratios of a round, and their rounding in the output
    "raw_sumo_steps_per_s": 1,
    "libsumo_floor_steps_per_s": 1,
    "env_steps_per_s": 1,
    "env_over_raw": 3,
    "floor_over_raw": 3,
    "env_over_floor": 3,
}


def _env_round(env: HighwayCruiseEnv, steps: int, seed: int) -> dict[str, float]:
    """One round of :func:`measure_env`: raw SUMO, the env, the floor (and the background
    cars of the first reset)."""
    env.reset(seed=seed)
    cars = len(env.plan.cars) if env.plan else 0
    raw = env.bridge.raw_steps_per_s(steps)  # the same simulation, stepped alone

    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    step_time = reset_time = 0.0
    episodes: list[list[tuple[float, float, float]]] = [[]]
    done = 0
    while done < steps:
        action = rng.uniform(-1, 1, size=2).astype(np.float32)
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(action)
        step_time += time.perf_counter() - t0
        done += 1
        st = env.ego.state
        episodes[-1].append((st.x, st.y, st.yaw))
        if term or trunc:
            t0 = time.perf_counter()
            env.reset()
            reset_time += time.perf_counter() - t0
            episodes.append([])

    # Same seed, same resets: the same traffic meets the same ego poses, minus the
    # env's Python side (controller, observation, reward, result conversion).
    env.reset(seed=seed)
    floor_time = 0.0
    for k, poses in enumerate(episodes):
        if k:
            env.reset()
        floor_time += env.bridge.replay_seconds(poses)
    return {
        "cars": cars,
        "raw_sumo_steps_per_s": raw,
        "libsumo_floor_steps_per_s": steps / floor_time,
        "env_steps_per_s": steps / step_time,
        "resets": len(episodes) - 1,
        "reset_s": reset_time,
    }


def _check_counts(steps: int, seed: int, rounds: int = 1) -> None:
    """``--steps`` >= 1 (every figure is a rate over them), ``--seed`` in range and
    ``--rounds`` >= 1."""
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ConfigError(f"--steps: {steps!r} must be an integer >= 1")
    check_seed(seed, "--seed")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise ConfigError(f"--rounds: {rounds!r} must be >= 1")


def bench_env(scenario_file: str | Path, steps: int, seed: int, rounds: int = 1) -> int:
    """Print the env figures (one line each, medians over ``rounds``; then JSON)."""
    r = measure_env(scenario_file, steps, seed, rounds)
    if rounds > 1:
        print(
            f"medians of {rounds} rounds, each ratio the median of the rounds' own "
            "(each round's in the JSON, key + _rounds)"
        )
    print(f"scenario            {r['scenario']} ({r['cars']} background cars at the first reset)")
    print(f"raw SUMO            {r['raw_sumo_steps_per_s']:10.1f} steps/s (simulationStep only)")
    print(
        f"libsumo floor       {r['libsumo_floor_steps_per_s']:10.1f} steps/s (the env's ego "
        "poses through moveToXY + simulationStep + subscription read only)"
    )
    print(f"env, random actions {r['env_steps_per_s']:10.1f} steps/s")
    print(f"ratio env / raw     {r['env_over_raw']:10.3f}  (target >= 0.75)")
    print(f"ratio floor / raw   {r['floor_over_raw']:10.3f}  (the best any such env can do)")
    print(f"ratio env / floor   {r['env_over_floor']:10.3f}")
    print(
        f"reset               {r['reset_ms']:10.2f} ms mean over {r['resets'] * rounds} resets "
        "(target <= 50)"
    )
    print(json.dumps(r))
    return 0


def bench_learner_cli(
    scenario_file: str | Path,
    agent_file: str | Path,
    steps: int,
    seed: int,
    backend: BackendName = "mp",
    rounds: int = 1,
) -> int:
    """Print bare-env vs A3C (1 and 2 workers; with ``backend="ray"`` also 2 Ray workers)
    steps/s and memory per worker (medians over ``rounds`` repetitions)."""
    from sumo_rl_drive.a3c.bench import bench_learner
    from sumo_rl_drive.a3c.config import load_agent
    from sumo_rl_drive.training import HighwayEnvFactory

    _check_counts(steps, seed, rounds)
    # fail early, in this process, on a bad file
    scenario = load_scenario(resolve_scenario(scenario_file))
    agent = load_agent(resolve_agent(agent_file))
    if backend == "ray":
        from sumo_rl_drive.a3c.ray_backend import import_ray

        import_ray()  # the extra: one line before any measurement
    r = bench_learner(HighwayEnvFactory(scenario), agent, steps, seed, backend, rounds)
    for k, v in r.items():
        print(f"{k:32s} {v}")
    print(json.dumps(r))
    return 0


def bench_breakdown_cli(
    scenario_file: str | Path,
    agent_file: str | Path,
    steps: int,
    seed: int,
    checkpoint: str | Path | None = None,
) -> int:
    """Print µs per training step of each part of the worker loop (and as JSON); from a
    checkpoint's agent and state if given (its agent replaces ``agent_file``)."""
    from sumo_rl_drive.a3c.breakdown import PART_LABELS, step_breakdown
    from sumo_rl_drive.a3c.checkpoint import read_checkpoint
    from sumo_rl_drive.a3c.config import load_agent
    from sumo_rl_drive.sim.bridge import SumoBridge
    from sumo_rl_drive.training import HighwayEnvFactory

    _check_counts(steps, seed)
    scenario = load_scenario(resolve_scenario(scenario_file))
    ckpt = read_checkpoint(resolve_checkpoint(checkpoint)) if checkpoint is not None else None
    agent = ckpt.agent if ckpt is not None else load_agent(resolve_agent(agent_file))
    factory = HighwayEnvFactory(scenario)
    r = step_breakdown(factory, agent, steps, seed, (SumoBridge, "step"), ckpt)
    for key, label in PART_LABELS.items():
        print(f"{r[key]:8.1f} µs/step  {label}")
    print(f"{r['total']:8.1f} µs/step  in all ({r['steps_per_s']:.0f} steps/s, one worker)")
    print(json.dumps(r))
    return 0
