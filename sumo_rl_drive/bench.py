"""``sumo-rl-drive bench``: env speed as a ratio to raw SUMO, measured in one run.

Machines are noisy, so every figure is printed next to a baseline measured in the same
process a moment before: raw SUMO (``simulationStep`` only, same network and traffic),
then the env with random actions, their ratio, and the reset time.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.scenario import load_scenario


def measure_env(scenario_file: str | Path, steps: int, seed: int) -> dict[str, Any]:
    """Raw SUMO steps/s, env steps/s (random actions), their ratio, reset time."""
    sc = load_scenario(scenario_file)
    env = HighwayCruiseEnv(sc)
    try:
        env.reset(seed=seed)
        cars = len(env.plan.cars) if env.plan else 0
        raw = env.bridge.raw_steps_per_s(steps)  # the same simulation, stepped alone

        rng = np.random.default_rng(seed)
        env.reset(seed=seed)
        step_time = reset_time = 0.0
        resets = done = 0
        while done < steps:
            action = rng.uniform(-1, 1, size=2).astype(np.float32)
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(action)
            step_time += time.perf_counter() - t0
            done += 1
            if term or trunc:
                t0 = time.perf_counter()
                env.reset()
                reset_time += time.perf_counter() - t0
                resets += 1
        env_rate = steps / step_time
    finally:
        env.close()
    return {
        "scenario": str(scenario_file),
        "cars": cars,
        "raw_sumo_steps_per_s": round(raw, 1),
        "env_steps_per_s": round(env_rate, 1),
        "env_over_raw": round(env_rate / raw, 3),
        "resets": resets,
        "reset_ms": round(1000 * reset_time / max(resets, 1), 2),
    }


def bench_env(scenario_file: str, steps: int, seed: int) -> int:
    """Print the env figures (one line each, then JSON)."""
    r = measure_env(scenario_file, steps, seed)
    print(f"scenario            {r['scenario']} ({r['cars']} background cars at the first reset)")
    print(f"raw SUMO            {r['raw_sumo_steps_per_s']:10.1f} steps/s (simulationStep only)")
    print(f"env, random actions {r['env_steps_per_s']:10.1f} steps/s")
    print(f"ratio env / raw     {r['env_over_raw']:10.3f}  (target >= 0.75)")
    print(
        f"reset               {r['reset_ms']:10.2f} ms mean over {r['resets']} resets "
        "(target <= 50)"
    )
    print(json.dumps(r))
    return 0


def bench_learner_cli(scenario_file: str, agent_file: str, steps: int, seed: int) -> int:
    """Print bare-env vs A3C (1 and 2 workers) steps/s and memory per worker."""
    from sumo_rl_drive.a3c.bench import bench_learner
    from sumo_rl_drive.a3c.config import load_agent
    from sumo_rl_drive.training import EnvFactory

    load_scenario(scenario_file)  # fail early, in this process, on a bad file
    r = bench_learner(
        EnvFactory(str(Path(scenario_file).resolve())), load_agent(agent_file), steps, seed
    )
    for k, v in r.items():
        print(f"{k:32s} {v}")
    print(json.dumps(r))
    return 0
