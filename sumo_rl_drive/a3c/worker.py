"""One A3C worker process: its own env, a local copy of the networks, Hogwild updates.

Each worker loops: pull the shared weights, act for up to ``t_max`` steps (or to the end of
the episode, or to the global step budget), compute n-step returns, back-propagate the
losses on the local networks, copy the gradients into the shared networks (always a copy,
never an alias; :mod:`sumo_rl_drive.a3c.update`) and step the shared optimizers. Finished
episodes and rollout statistics go to the trainer through the worker's own queue; the
trainer is the only process that writes files.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import gymnasium
import numpy as np
import torch

from sumo_rl_drive.a3c.acting import ActingView, ValueView
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.episodes import EnvContractError, EpisodeTracker
from sumo_rl_drive.a3c.messages import RolloutDone, WorkerExit, WorkerFailed
from sumo_rl_drive.a3c.networks import Actor, Critic, build_models
from sumo_rl_drive.a3c.returns import bootstrap_value
from sumo_rl_drive.a3c.shared_models import SharedModels
from sumo_rl_drive.a3c.update import a3c_update, set_learner_numerics, sync_local
from sumo_rl_drive.errors import TrainingError, enable_crash_traces
from sumo_rl_drive.provenance import source_digest

EnvFactory = Callable[[int], gymnasium.Env]
"""``env_factory(seed) -> env``: picklable (module-level function or functools.partial)."""


class SourceChangedError(TrainingError):
    """The package source differs from the trainer's: a replacement would differ too."""


class Counter(Protocol):
    """The shared global step counter: ``multiprocessing.Value('q', lock=ctx.Lock())``.

    A plain (non-reentrant) lock, so the trainer can release it if a worker is killed while
    holding it; access the number through ``get_obj().value`` (``.value`` locks again).
    """

    def get_lock(self) -> Any: ...

    def get_obj(self) -> Any: ...


class Flag(Protocol):
    """A shared stop flag (``multiprocessing.RawValue('b')``): read without a lock."""

    value: int


@dataclass(frozen=True)
class WorkerSpec:
    """What one worker process needs besides the shared objects (all picklable)."""

    slot: int
    seed: int
    env_factory: EnvFactory
    agent: AgentConfig
    obs_size: int
    action_size: int
    step_budget: int
    trainer_pid: int = 0  # the trainer's pid; 0 = whatever parent the worker starts with
    source_digest: str = ""  # the trainer's provenance.source_digest(); "" = not checked


def derive_seed(run_seed: int, slot: int, launch: int) -> int:
    """A 32-bit seed for worker ``slot``'s ``launch``-th process (replacements differ)."""
    state = np.random.SeedSequence((run_seed, slot, launch)).generate_state(1, dtype=np.uint32)
    return int(state[0])


def next_launch(
    template: WorkerSpec, run_seed: int, launches: list[int], slot: int
) -> tuple[WorkerSpec, int]:
    """The spec of ``slot``'s next worker (its seed derived from the run seed, the slot
    and its launch count) and that launch's number; counts the launch in ``launches``."""
    launch = launches[slot]
    launches[slot] += 1
    seed = derive_seed(run_seed, slot, launch)
    return dataclasses.replace(template, slot=slot, seed=seed), launch


def reserve_step(counter: Counter, budget: int) -> int | None:
    """Claim the next global step (1-based) under the counter's lock; ``None`` at the budget."""
    with counter.get_lock():
        raw = counter.get_obj()  # ``counter.value`` would take the (non-reentrant) lock again
        if raw.value >= budget:
            return None
        raw.value += 1
        return int(raw.value)


def peak_rss_kb() -> int:
    """This process's own peak resident set size [KiB], -1 if unknown.

    Linux: ``VmHWM`` of ``/proc/self/status``. Not ``ru_maxrss``: across the fork+exec of
    a spawned process the kernel keeps the parent's peak in it, so every worker would
    report at least the trainer's RSS at the time it was started.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    try:
        import resource
    except ImportError:  # not on POSIX
        return -1
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # may include the parent's


def run_worker(
    spec: WorkerSpec, shared: SharedModels, counter: Counter, stop: Flag, queue: Any
) -> None:
    """Process entry point: train until the budget or the stop flag, then report and exit."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the trainer handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the trainer's "stop" (cli: train)
    set_learner_numerics()
    try:
        _train_loop(spec, shared, counter, stop, queue)
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        fatal = isinstance(exc, (EnvContractError, SourceChangedError))
        queue.put(WorkerFailed(spec.slot, error, fatal))
        raise
    queue.put(WorkerExit(spec.slot, peak_rss_kb()))


def worker_main(
    spec: WorkerSpec, shared: SharedModels, counter: Counter, stop: Flag, queue: Any
) -> None:
    """The worker process's target: :func:`run_worker`; a known fatal error (the env
    breaks the contract, the source changed) ends it with exit code 1 and no traceback,
    since the trainer reports it in one line."""
    try:
        run_worker(spec, shared, counter, stop, queue)
    except (EnvContractError, SourceChangedError):
        queue.close()
        queue.join_thread()  # the WorkerFailed message leaves before the process does
        sys.exit(1)


def _check_spaces(env: gymnasium.Env, spec: WorkerSpec) -> tuple[np.ndarray, np.ndarray]:
    space = env.action_space
    if not isinstance(space, gymnasium.spaces.Box) or space.shape != (spec.action_size,):
        raise EnvContractError(
            f"action space must be Box of shape ({spec.action_size},), got {space}"
        )
    obs_space = env.observation_space
    if obs_space.shape != (spec.obs_size,):
        raise EnvContractError(
            f"observation shape must be ({spec.obs_size},), got {obs_space.shape}"
        )
    return space.low.astype(np.float32), space.high.astype(np.float32)


def _train_loop(
    spec: WorkerSpec, shared: SharedModels, counter: Counter, stop: Flag, queue: Any
) -> None:
    """The multiprocess worker: rollouts until the budget, the stop flag or the trainer's
    death (the worker is then re-parented)."""
    # If the trainer dies (kill -9) we are re-parented: stop. Its pid comes from the spec,
    # since the trainer may already be gone by the time this line runs.
    trainer_pid = spec.trainer_pid or os.getppid()
    link = SharedMemoryLink(shared, counter, queue, spec.step_budget)
    with RolloutLoop(spec, link) as loop:
        while not stop.value and os.getppid() == trainer_pid and loop.rollout():
            pass


class LearnerLink(Protocol):
    """How a worker reaches the learner's shared state (:mod:`sumo_rl_drive.a3c.backends`):
    shared memory in one machine's processes, a parameter server elsewhere."""

    def pull(self, actor: Actor, critic: Critic) -> None:
        """Copy the current shared weights (and observation statistics) into the local nets."""

    def reserve(self) -> int | None:
        """The next global step (1-based) for this worker; ``None`` at the budget."""

    def push(self, rollout: Rollout, actor: Actor, critic: Critic, agent: AgentConfig) -> Any:
        """Apply one rollout's update (its gradients, its observations to the statistics)
        to the shared state; returns its :class:`UpdateStats`."""

    def send(self, message: Any) -> None:
        """Report an episode or a rollout to the trainer."""


class Rollout(NamedTuple):
    """What one rollout hands to the learner."""

    obs: torch.Tensor  # (T, obs_size) states s_0 .. s_{T-1}
    actions: torch.Tensor  # (T, action_size) sampled, unclipped actions
    rewards: list[float]
    bootstrap: float  # V(s_T), 0 if terminal


class SharedMemoryLink:
    """:class:`LearnerLink` of the multiprocess backend: the shared-memory networks and
    optimizers (Hogwild), the locked step counter and the worker's own queue."""

    def __init__(self, shared: SharedModels, counter: Counter, queue: Any, budget: int) -> None:
        self.shared, self.counter, self.queue = shared, counter, queue
        self.budget = budget

    def pull(self, actor: Actor, critic: Critic) -> None:
        sync_local(actor, self.shared.actor)
        sync_local(critic, self.shared.critic)

    def reserve(self) -> int | None:
        return reserve_step(self.counter, self.budget)

    def push(self, rollout: Rollout, actor: Actor, critic: Critic, agent: AgentConfig) -> Any:
        for net in (self.shared.actor, self.shared.critic):
            if net.obs_norm is not None:  # for the next rollouts; this one keeps its own
                net.obs_norm.update(rollout.obs)
        return a3c_update(*rollout, actor, critic, self.shared, agent)

    def send(self, message: Any) -> None:
        self.queue.put(message)


class RolloutLoop:
    """A worker's env, local networks and acting path, one rollout per :meth:`rollout`
    (a context manager: the env is closed on exit)."""

    def __init__(self, spec: WorkerSpec, link: LearnerLink) -> None:
        enable_crash_traces()  # a worker killed by a signal names the Python line
        if spec.source_digest and (mine := source_digest()) != spec.source_digest:
            raise SourceChangedError(
                f"the sumo_rl_drive source changed since the trainer started (digest "
                f"{spec.source_digest}, now {mine}); stop and --resume to train on the new code"
            )
        self.spec, self.link, self.agent = spec, link, spec.agent
        torch.manual_seed(spec.seed)
        self.noise = np.random.default_rng(spec.seed)  # the action noise, this worker's own
        self.actor, self.critic = build_models(spec.obs_size, spec.action_size, spec.agent)
        self.act = ActingView(self.actor)
        self.value = ValueView(self.critic)
        self.env = spec.env_factory(spec.seed)
        try:
            self.low, self.high = _check_spaces(self.env, spec)
            self.env.action_space.seed(spec.seed)
            obs, _ = self.env.reset(seed=spec.seed)
            if np.shape(obs) != (spec.obs_size,):
                raise EnvContractError(
                    f"reset() returned obs of shape {np.shape(obs)}, expected ({spec.obs_size},)"
                )
        except BaseException:
            self.env.close()
            raise
        self.obs = obs
        self.episode = EpisodeTracker()

    def __enter__(self) -> RolloutLoop:
        return self

    def __exit__(self, *exc: object) -> None:
        self.env.close()

    def rollout(self) -> bool:
        """Pull the weights, act up to ``t_max`` steps (or to the episode's end, or the
        budget), push the update; False once the step budget is spent."""
        spec, link, env, agent = self.spec, self.link, self.env, self.agent
        link.pull(self.actor, self.critic)
        self.act.refresh()
        self.value.refresh()
        obs = self.obs
        obs_list: list[np.ndarray] = []
        act_list: list[np.ndarray] = []
        rewards: list[float] = []
        sim_dt, terminated, ended, budget_left = 0.0, False, False, True
        for _ in range(agent.t_max):
            gstep = link.reserve()
            if gstep is None:
                budget_left = False
                break
            obs_now = np.asarray(obs, dtype=np.float32)
            mean, var = self.act(obs_now)
            z = self.noise.standard_normal(mean.shape, dtype=np.float32)
            raw = mean + np.sqrt(var) * z  # the sample; the env gets it clipped
            clipped = np.minimum(np.maximum(raw, self.low), self.high)  # np.clip's wrapper: ~4 µs
            obs, reward, terminated, truncated, info = env.step(clipped)
            if not (np.isfinite(obs).all() and math.isfinite(float(reward))):
                raise EnvContractError(f"env returned a non-finite obs or reward {reward!r}")
            obs_list.append(obs_now)
            act_list.append(raw)
            rewards.append(float(reward))
            sim_dt += self.episode.add(float(reward), info)
            if terminated or truncated:
                link.send(self.episode.finish(spec.slot, gstep, info, bool(truncated)))
                ended = True
                break
        if rewards:
            v_last = 0.0 if terminated else self.value(np.asarray(obs, dtype=np.float32))
            rollout = Rollout(
                torch.from_numpy(np.stack(obs_list)),
                torch.from_numpy(np.stack(act_list)),
                rewards,
                bootstrap_value(bool(terminated), v_last),
            )
            stats = link.push(rollout, self.actor, self.critic, agent)
            link.send(RolloutDone(spec.slot, len(rewards), sim_dt, stats))
        if ended:
            obs, _ = env.reset()
            self.episode = EpisodeTracker()
        self.obs = obs
        return budget_left
