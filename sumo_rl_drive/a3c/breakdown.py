"""Where a training step's time goes: the worker loop run in this process, its parts timed.

``step_breakdown`` runs the real worker loop (:func:`~sumo_rl_drive.a3c.worker._train_loop`)
on one env for ``steps`` global steps, with the shared networks in this process, and times
its parts by wrapping them for the duration of the run. Figures are wall-clock µs per
global step, so they add up to the whole step; the wrappers cost about 1 µs per call.
"""

from __future__ import annotations

import queue
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch
import torch.multiprocessing as mp

from sumo_rl_drive.a3c import worker
from sumo_rl_drive.a3c.acting import ActingView
from sumo_rl_drive.a3c.checkpoint import Checkpoint, restore_shared
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.shared_models import build_shared_models
from sumo_rl_drive.a3c.update import set_learner_numerics
from sumo_rl_drive.errors import ConfigError

PART_LABELS = {
    "env_sim": "libsumo: move the ego, simulation step, subscription read",
    "env_python": "env, Python side: controller, model, observation, reward, checks",
    "env_reset": "env resets (new traffic in SUMO)",
    "act": "acting: actor forward + sample",
    "update": "A3C update: losses, backward, clip, hand-off, RMSprop",
    "sync": "pull the shared weights into the local nets",
    "loop": "the rest of the worker loop (step counter, records, checks)",
}


def step_breakdown(
    env_factory: worker.EnvFactory,
    agent: AgentConfig,
    steps: int,
    seed: int = 0,
    bridge_step: tuple[type, str] | None = None,
    checkpoint: Checkpoint | None = None,
) -> dict[str, float]:
    """µs per global step of each part of :data:`PART_LABELS`, plus ``total`` and
    ``steps_per_s``. ``bridge_step`` (class, method) is the env's simulator call inside
    ``env.step``, split off as ``env_sim``. With ``checkpoint``, the shared networks and
    optimizers start from its state (its agent should be ``agent``), as a resumed run.

    Raises:
        ConfigError: the checkpoint's networks do not fit the env's spaces.
    """
    env = env_factory(seed)
    obs_size = int(np.prod(env.observation_space.shape or (0,)))
    action_size = int(np.prod(env.action_space.shape or (0,)))
    env_type = type(env)  # a wrapper's step is timed as a whole
    env.close()
    threads = torch.get_num_threads()
    set_learner_numerics()  # as a worker process
    times: defaultdict[str, float] = defaultdict(float)
    try:
        shared = build_shared_models(agent, obs_size, action_size, seed)
        if checkpoint is not None:
            if (checkpoint.obs_size, checkpoint.action_size) != (obs_size, action_size):
                raise ConfigError(
                    f"{checkpoint.path}: observation/action sizes {checkpoint.obs_size}/"
                    f"{checkpoint.action_size}, the scenario's env has {obs_size}/{action_size}"
                )
            restore_shared(checkpoint, shared)
        ctx = mp.get_context("spawn")
        counter, stop = ctx.Value("q", 0, lock=ctx.Lock()), ctx.RawValue("b", 0)
        spec = worker.WorkerSpec(0, seed, env_factory, agent, obs_size, action_size, steps)
        with _timed(times, env_type, bridge_step):
            t0 = time.perf_counter()
            worker._train_loop(spec, shared, counter, stop, queue.Queue())
            total = time.perf_counter() - t0
    finally:
        torch.set_num_threads(threads)
        torch.set_flush_denormal(False)
    times["env_python"] -= times["env_sim"]  # env.step's own time, the simulator call apart
    times["loop"] = total - sum(times[k] for k in PART_LABELS if k != "loop")
    out = {k: times[k] / steps * 1e6 for k in PART_LABELS}
    out["total"] = total / steps * 1e6
    out["steps_per_s"] = steps / total if total > 0 else float("nan")
    return out


@contextmanager
def _timed(
    times: defaultdict[str, float], env_type: type, bridge_step: tuple[type, str] | None
) -> Iterator[None]:
    """Wrap the timed parts for the duration of the block, then put them back."""
    targets: list[tuple[Any, str, str]] = [
        (env_type, "step", "env_python"),
        (env_type, "reset", "env_reset"),
        (ActingView, "__call__", "act"),
        (worker, "a3c_update", "update"),
        (worker, "sync_local", "sync"),
    ]
    if bridge_step is not None:
        targets.append((*bridge_step, "env_sim"))
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in targets]
    active: list[str] = []  # the parts being timed, outermost first
    try:
        for (owner, name, key), (_, _, original) in zip(targets, saved, strict=True):
            setattr(owner, name, _clock(original, times, key, active))
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def _clock(
    func: Callable[..., Any], times: defaultdict[str, float], key: str, active: list[str]
) -> Callable[..., Any]:
    """``func``, adding its time to ``times[key]``; the simulator call counts apart only
    inside ``env.step`` (a reset's own simulation steps stay the reset's)."""

    def timed(*args: Any, **kwargs: Any) -> Any:
        if key == "env_sim" and active[-1:] != ["env_python"]:
            return func(*args, **kwargs)
        active.append(key)
        t0 = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            times[key] += time.perf_counter() - t0
            active.pop()

    return timed
