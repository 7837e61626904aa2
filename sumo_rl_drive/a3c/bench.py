"""Throughput of the learner against the bare env, in one call (the CLI's ``bench``).

Measures, each over ``steps_per_run`` global env steps:

- the bare env in this process with random actions (resets included);
- A3C through the real :func:`train` with 1 worker and with 2 workers, in temporary run
  directories. Their steps/s run from the first to the last env step seen by the trainer,
  so process start-up is excluded;
- the ratios (learner overhead: 1 worker / bare; scaling: 2 workers / 1 worker, ideally 2
  on two free cores) and each worker process's peak RSS;
- with ``backend="ray"``, A3C with 2 workers on the Ray backend too (a local Ray), and
  ``ray_over_mp``: its steps/s over the mp backend's with 2 workers, same run.

With ``rounds > 1`` the whole sequence runs that many times and each figure is the median
over the rounds (a ratio: the median of the rounds' own ratios, each from measurements
minutes apart at most), with the rounds' values beside it: on a machine whose speed drifts
between runs, one sequence can put the bare env and A3C in different weather.
"""

from __future__ import annotations

import math
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from sumo_rl_drive.a3c.backend import BackendName
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.trainer import TrainConfig, TrainSummary, train
from sumo_rl_drive.a3c.worker import EnvFactory
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.seeds import check_seed


def bare_env_steps_per_s(env_factory: EnvFactory, steps: int, seed: int) -> float:
    """Env steps per second with uniformly random actions, single process [steps/s]."""
    env = env_factory(seed)
    try:
        env.action_space.seed(seed)
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        elapsed = time.perf_counter() - t0
    finally:
        env.close()
    return steps / elapsed if elapsed > 0 else float("inf")


def bench_learner(
    env_factory: EnvFactory,
    agent: AgentConfig,
    steps_per_run: int,
    seed: int = 0,
    backend: BackendName = "mp",
    rounds: int = 1,
) -> dict[str, Any]:
    """Bare env vs A3C with 1 and 2 workers; returns the figures (keys as named below).

    Returns:
        ``steps_per_run``, ``cpu_count``, ``rounds``, ``bare_env_steps_per_s``,
        ``a3c_1_worker_steps_per_s``, ``a3c_2_workers_steps_per_s``,
        ``ratio_1_worker_to_bare``, ``ratio_2_workers_to_1_worker``,
        ``learner_overhead_ms`` (1 / the 1-worker steps/s - 1 / the bare env's, per step),
        ``peak_rss_mb_1_worker`` and ``peak_rss_mb_2_workers`` (lists, one per worker
        process [MiB], over all rounds); with ``backend="ray"`` also
        ``ray_2_workers_steps_per_s`` and ``ray_over_mp``. Each figure is the median over
        the rounds; with ``rounds > 1`` each also has its rounds' values as a list under
        its key + ``_rounds``.
    """
    if steps_per_run < 1:
        raise ConfigError(f"steps_per_run: {steps_per_run} must be >= 1")
    if rounds < 1:
        raise ConfigError(f"rounds: {rounds} must be >= 1")
    check_seed(seed, "seed")
    per_round = [
        _one_round(env_factory, agent, steps_per_run, seed, backend) for _ in range(rounds)
    ]
    out: dict[str, Any] = {"steps_per_run": steps_per_run, "cpu_count": os.cpu_count(),
                           "rounds": rounds}  # fmt: skip
    for key in per_round[0]:
        values = [r[key] for r in per_round]
        if key.startswith("peak_rss"):
            out[key] = [mb for v in values for mb in v]
            continue
        # a figure a round could not measure (NaN: its run ended within one supervision
        # poll, too short to time) is left out of the median
        measured = [v for v in values if not (isinstance(v, float) and math.isnan(v))]
        out[key] = statistics.median(measured) if measured else float("nan")
        if rounds > 1:
            out[f"{key}_rounds"] = values
    return out


def _one_round(
    env_factory: EnvFactory, agent: AgentConfig, steps: int, seed: int, backend: BackendName
) -> dict[str, Any]:
    """One sequence of the measurements: its figures (without the run's constants)."""
    bare = bare_env_steps_per_s(env_factory, steps, seed)
    runs: dict[int, TrainSummary] = {}
    with tempfile.TemporaryDirectory(prefix="a3c-bench-") as tmp:
        for workers in (1, 2):
            config = TrainConfig(
                env_factory=env_factory,
                agent=agent,
                steps=steps,
                out_dir=Path(tmp) / f"workers-{workers}",
                workers=workers,
                seed=seed,
            )
            runs[workers] = train(config)
        if backend == "ray":
            ray_config = TrainConfig(env_factory=env_factory, agent=agent, steps=steps,
                                     out_dir=Path(tmp) / "ray-2", workers=2, seed=seed,
                                     backend="ray")  # fmt: skip
            runs[-2] = train(ray_config)
    one, two = runs[1].steps_per_s, runs[2].steps_per_s
    nan = float("nan")
    extra: dict[str, Any] = {}
    if backend == "ray":
        ray_two = runs[-2].steps_per_s
        extra = {"ray_2_workers_steps_per_s": ray_two,
                 "ray_over_mp": ray_two / two if two > 0 else nan}  # fmt: skip
    return {
        "bare_env_steps_per_s": bare,
        "a3c_1_worker_steps_per_s": one,
        "a3c_2_workers_steps_per_s": two,
        "ratio_1_worker_to_bare": one / bare if bare > 0 else nan,
        "ratio_2_workers_to_1_worker": two / one if one > 0 else nan,
        "learner_overhead_ms": 1e3 * (1 / one - 1 / bare) if one > 0 and bare > 0 else nan,
        "peak_rss_mb_1_worker": list(runs[1].worker_peak_rss_mb),
        "peak_rss_mb_2_workers": list(runs[2].worker_peak_rss_mb),
        **extra,
    }
