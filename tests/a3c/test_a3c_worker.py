"""The worker's loop run in-process on stub envs: bootstrapping, messages, budget, seeds."""

from __future__ import annotations

import os
import queue
import signal
import time
from typing import Any

import gymnasium
import numpy as np
import pytest
import torch
import torch.multiprocessing as mp
from helpers import shared_models

from sumo_rl_drive.a3c import worker as worker_mod
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import REQUIRED_INFO_KEYS, EnvContractError, EpisodeRecord
from sumo_rl_drive.a3c.messages import RolloutDone
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.pool import WorkerPool
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.a3c.update import UpdateStats
from sumo_rl_drive.a3c.worker import (
    WorkerSpec,
    derive_seed,
    peak_rss_kb,
    reserve_step,
)

AGENT = AgentConfig(hidden_sizes=(8,), t_max=3)


class FixedLengthEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Episodes of 5 steps ending by termination ("collision") or by the time limit."""

    def __init__(self, terminate: bool, info_keys: tuple[str, ...] = REQUIRED_INFO_KEYS):
        self.observation_space = gymnasium.spaces.Box(-10, 10, (3,), np.float32)
        self.action_space = gymnasium.spaces.Box(-1, 1, (2,), np.float32)
        self.terminate = terminate
        self.info_keys = info_keys
        self.t = 0
        self.closed = 0

    @staticmethod
    def obs_at(t: int) -> np.ndarray:
        return np.array([t, 1.0, -1.0], dtype=np.float32) * 0.3

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return self.obs_at(0), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        assert np.all(np.abs(action) <= 1.0)  # the env only ever sees clipped actions
        self.t += 1
        end = self.t == 5
        info = {
            "speed_kmh": 36.0 * self.t,
            "collision": end and self.terminate,
            "offroad": False,
            "sim_time_s": 0.1 * self.t,
        }
        info = {k: v for k, v in info.items() if k in self.info_keys}
        return self.obs_at(self.t), 1.0, end and self.terminate, end and not self.terminate, info

    def close(self) -> None:
        self.closed += 1


def _run(env: FixedLengthEnv, budget: int, monkeypatch: pytest.MonkeyPatch) -> tuple[list, list]:
    calls: list[tuple[int, float, float]] = []

    def fake_update(
        obs: torch.Tensor,
        actions: torch.Tensor,
        rewards: list[float],
        bootstrap: float,
        actor: Any,
        critic: Any,
        *args: Any,
        **kw: Any,
    ) -> UpdateStats:
        with torch.no_grad():
            v_end = float(critic(torch.as_tensor(env.obs_at(env.t))))
        calls.append((len(rewards), bootstrap, v_end))
        return UpdateStats(0.0, 0.0, 0.0)

    monkeypatch.setattr(worker_mod, "a3c_update", fake_update)
    torch.manual_seed(0)
    actor, critic = build_models(3, 2, AGENT)
    shared = SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=1e-3),
        SharedRMSprop(critic.parameters(), lr=1e-3),
    )
    ctx = mp.get_context("spawn")
    counter, stop = ctx.Value("q", 0, lock=ctx.Lock()), ctx.RawValue("b", 0)
    spec = WorkerSpec(1, 123, lambda seed: env, AGENT, 3, 2, budget)
    out: queue.Queue[Any] = queue.Queue()
    worker_mod._train_loop(spec, shared, counter, stop, out)
    assert counter.get_obj().value == budget
    assert env.closed == 1
    return calls, [out.get_nowait() for _ in range(out.qsize())]


def test_time_limit_bootstraps_from_value_and_termination_from_zero(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls, _ = _run(FixedLengthEnv(terminate=False), 10, monkeypatch)
    # rollouts: 3 steps (cut by t_max), 2 (time limit), 3 (cut), 2 (time limit)
    assert [n for n, _, _ in calls] == [3, 2, 3, 2]
    for _, bootstrap, v_end in calls:
        assert bootstrap == pytest.approx(v_end) and bootstrap != 0.0
    calls, _ = _run(FixedLengthEnv(terminate=True), 10, monkeypatch)
    assert [n for n, _, _ in calls] == [3, 2, 3, 2]
    assert [b == 0.0 for _, b, _ in calls] == [False, True, False, True]


def test_messages_describe_episodes_and_cover_the_budget(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _, messages = _run(FixedLengthEnv(terminate=True), 12, monkeypatch)
    episodes = [m for m in messages if isinstance(m, EpisodeRecord)]
    rollouts = [m for m in messages if isinstance(m, RolloutDone)]
    assert sum(r.steps for r in rollouts) == 12  # the last rollout is cut by the budget
    assert sum(r.sim_time_s for r in rollouts) == pytest.approx(0.5 + 0.5 + 0.2)
    assert [(e.global_step, e.steps, e.end, e.collisions) for e in episodes] == [
        (5, 5, "collision", 1),
        (10, 5, "collision", 1),
    ]
    first = episodes[0]
    assert first.worker == 1 and first.ret == 5.0 and first.sim_time_s == pytest.approx(0.5)
    assert first.mean_speed_kmh == pytest.approx(36.0 * 3)  # mean of 36, 72, ..., 180


def test_time_limit_episode_end(monkeypatch: pytest.MonkeyPatch) -> None:
    _, messages = _run(FixedLengthEnv(terminate=False), 5, monkeypatch)
    (episode,) = [m for m in messages if isinstance(m, EpisodeRecord)]
    assert (episode.end, episode.collisions) == ("time_limit", 0)


def test_missing_info_key_is_a_contract_error(monkeypatch: pytest.MonkeyPatch) -> None:
    env = FixedLengthEnv(terminate=True, info_keys=("speed_kmh", "collision", "offroad"))
    with pytest.raises(EnvContractError, match="sim_time_s"):
        _run(env, 5, monkeypatch)


def test_reserve_step_stops_at_the_budget() -> None:
    ctx = mp.get_context("spawn")
    counter = ctx.Value("q", 0, lock=ctx.Lock())
    assert [reserve_step(counter, 3) for _ in range(5)] == [1, 2, 3, None, None]


def test_worker_seeds_differ_by_slot_launch_and_run() -> None:
    seeds = {
        derive_seed(run, slot, launch) for run in (0, 1) for slot in range(4) for launch in range(3)
    }
    assert len(seeds) == 24
    assert derive_seed(7, 1, 0) == derive_seed(7, 1, 0)


def _hold_lock_forever(counter: Any, held: Any) -> None:
    counter.get_lock().acquire()
    held.set()
    while True:
        time.sleep(1.0)


@pytest.mark.slow
def test_lock_held_by_a_killed_worker_is_released(capfd: pytest.CaptureFixture[str]) -> None:
    ctx = mp.get_context("spawn")
    counter, held = ctx.Value("q", 0, lock=ctx.Lock()), ctx.Event()
    proc = ctx.Process(target=_hold_lock_forever, args=(counter, held), daemon=True)
    proc.start()
    assert held.wait(60) and proc.pid is not None
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(10)
    pool = WorkerPool(ctx, None, 0, None, counter, ctx.RawValue("b", 0), [], 0, 1.0)  # type: ignore[arg-type]
    pool._unstick_counter()
    assert reserve_step(counter, 5) == 1  # would block forever without the release
    assert "held the step counter's lock" in capfd.readouterr().err
    pool._unstick_counter()  # a free lock is left alone
    assert reserve_step(counter, 5) == 2


def test_peak_rss_of_a_spawned_process_is_its_own() -> None:
    """A worker spawned by a trainer holding 300 MiB reports its own peak, not the
    trainer's (ru_maxrss would report at least 300 MiB here)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ballast = np.ones(300 * 1024 * 1024, dtype=np.uint8)  # written, so resident
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        child_kb = pool.submit(peak_rss_kb).result(timeout=60)
    # the child imports torch like the parent did, but holds no ballast
    assert 0 < child_kb < peak_rss_kb() - 250 * 1024
    assert ballast[-1] == 1


def test_worker_merges_every_observation_it_acted_on_into_the_shared_statistics() -> None:
    agent = AgentConfig(hidden_sizes=(8,), t_max=3, obs_normalization=True)
    torch.manual_seed(0)
    shared = shared_models(agent, 3, 2)
    env = FixedLengthEnv(terminate=True)
    ctx = mp.get_context("spawn")
    counter, stop = ctx.Value("q", 0, lock=ctx.Lock()), ctx.RawValue("b", 0)
    spec = WorkerSpec(1, 123, lambda seed: env, agent, 3, 2, 10)
    worker_mod._train_loop(spec, shared, counter, stop, queue.Queue())
    # acted on t = 0..4 twice (two 5-step episodes)
    seen = np.array([FixedLengthEnv.obs_at(t) for t in [0, 1, 2, 3, 4] * 2], dtype=np.float64)
    for net in (shared.actor, shared.critic):
        assert net.obs_norm is not None and float(net.obs_norm.count) == 10
        np.testing.assert_allclose(net.obs_norm.mean.numpy(), seen.mean(axis=0), rtol=1e-6)


def test_a_worker_on_changed_source_stops_the_run() -> None:
    """A worker whose package source differs from the trainer's fails fatally (the
    trainer then stops instead of replacing it) before it builds an env."""
    from sumo_rl_drive.a3c.messages import WorkerFailed
    from sumo_rl_drive.a3c.worker import SourceChangedError
    from sumo_rl_drive.provenance import source_digest

    def no_env(seed: int) -> Any:
        raise AssertionError("the env must not be built")

    ctx = mp.get_context("spawn")
    counter, stop = ctx.Value("q", 0, lock=ctx.Lock()), ctx.RawValue("b", 0)
    shared = shared_models(AGENT, 3, 2)
    out: queue.Queue[Any] = queue.Queue()
    spec = WorkerSpec(1, 123, no_env, AGENT, 3, 2, 10, source_digest="0123456789abcdef")
    sigint, threads = signal.getsignal(signal.SIGINT), torch.get_num_threads()
    try:  # run_worker ignores SIGINT and uses one thread, as a worker process does
        with pytest.raises(SourceChangedError, match="source changed"):
            worker_mod.run_worker(spec, shared, counter, stop, out)
    finally:
        signal.signal(signal.SIGINT, sigint)
        torch.set_num_threads(threads)
    failed = out.get_nowait()
    assert isinstance(failed, WorkerFailed) and failed.fatal and "--resume" in failed.error
    assert len(source_digest()) == 16 and source_digest() == source_digest()
