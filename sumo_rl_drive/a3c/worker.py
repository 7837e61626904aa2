"""One A3C worker process: its own env, a local copy of the networks, Hogwild updates.

Each worker loops: pull the shared weights, act for up to ``t_max`` steps (or to the end of
the episode, or to the global step budget), compute n-step returns, back-propagate the
losses on the local networks, copy the gradients into the shared networks (always a copy,
never an alias; see :func:`copy_grads_to_shared`) and step the shared optimizers. Finished
episodes and rollout statistics go to the trainer through the worker's own queue; the
trainer is the only process that writes files.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from queue import Empty
from typing import Any, NamedTuple, Protocol

import gymnasium
import numpy as np
import torch
from torch import nn

from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import Actor, Critic, build_models, gaussian
from sumo_rl_drive.a3c.returns import advantages, bootstrap_value, n_step_returns
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.errors import TrainingError
from sumo_rl_drive.provenance import source_digest

EnvFactory = Callable[[int], gymnasium.Env]
"""``env_factory(seed) -> env``: picklable (module-level function or functools.partial)."""

GradHandoff = Callable[[nn.Module, nn.Module], None]

REQUIRED_INFO_KEYS = ("speed_kmh", "collision", "offroad", "sim_time_s")


class EnvContractError(TrainingError):
    """The env breaks the learner's contract (spaces, info keys): restarting cannot help."""


class SourceChangedError(TrainingError):
    """The package source differs from the trainer's: a replacement would differ too."""


class RolloutDone(NamedTuple):
    """A worker applied one update: ``steps`` env steps covering ``sim_time_s`` [s]."""

    slot: int
    steps: int
    sim_time_s: float


class EpisodeDone(NamedTuple):
    """A finished episode. ``global_step`` is the global step of its last env step."""

    slot: int
    global_step: int
    steps: int
    sim_time_s: float
    ret: float
    end: str
    collisions: int
    mean_speed_kmh: float


class WorkerExit(NamedTuple):
    """A worker stopped normally; ``peak_rss_kb`` is its own peak RSS [KiB] (-1 unknown)."""

    slot: int
    peak_rss_kb: int


class WorkerFailed(NamedTuple):
    """A worker's env or update raised; ``fatal`` when a replacement would fail the same way."""

    slot: int
    error: str
    fatal: bool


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


@dataclass
class SharedModels:
    """The networks and optimizers in shared memory, built by the trainer before any worker."""

    actor: Actor
    critic: Critic
    actor_opt: SharedRMSprop
    critic_opt: SharedRMSprop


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


def reserve_step(counter: Counter, budget: int) -> int | None:
    """Claim the next global step (1-based) under the counter's lock; ``None`` at the budget."""
    with counter.get_lock():
        raw = counter.get_obj()  # ``counter.value`` would take the (non-reentrant) lock again
        if raw.value >= budget:
            return None
        raw.value += 1
        return int(raw.value)


def copy_grads_to_shared(local: nn.Module, shared: nn.Module) -> None:
    """Set ``shared``'s gradients to copies of ``local``'s (``None`` where local has none).

    Always copies, so the shared ``.grad`` never aliases a local tensor that
    ``zero_grad(set_to_none=True)`` would later orphan (SPEC section 9).
    """
    for lp, sp in zip(local.parameters(), shared.parameters(), strict=True):
        if lp.grad is None:
            sp.grad = None
        elif sp.grad is None or sp.grad.shape != lp.grad.shape:
            sp.grad = lp.grad.detach().clone()
        else:
            sp.grad.copy_(lp.grad)


def sync_local(local: nn.Module, shared: nn.Module) -> None:
    """Copy the shared weights into the local network."""
    local.load_state_dict(shared.state_dict())


def apply_gradients(
    local: nn.Module,
    shared: nn.Module,
    optimizer: torch.optim.Optimizer,
    max_grad_norm: float | None,
    handoff: GradHandoff = copy_grads_to_shared,
) -> None:
    """Clip ``local``'s gradient norm, hand the gradients to ``shared``, step ``optimizer``."""
    if max_grad_norm is not None:
        nn.utils.clip_grad_norm_(local.parameters(), max_grad_norm)
    handoff(local, shared)
    optimizer.step()


def _finite_update(policy_loss: torch.Tensor, value_loss: torch.Tensor, *models: nn.Module) -> bool:
    """Whether the losses and every gradient are finite (else the update is skipped)."""
    if not (torch.isfinite(policy_loss) and torch.isfinite(value_loss)):
        return False
    return all(
        p.grad is None or bool(torch.isfinite(p.grad).all()) for m in models for p in m.parameters()
    )


def _dump_rollout(
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: Sequence[float],
    bootstrap: float,
    actor: nn.Module,
    critic: nn.Module,
) -> None:
    """Save a rollout whose update was not finite, and say where on stderr."""
    fd, path = tempfile.mkstemp(prefix="a3c-nonfinite-rollout-", suffix=".pt")
    os.close(fd)
    torch.save(
        {
            "obs": obs,
            "actions": actions,
            "rewards": list(rewards),
            "bootstrap": bootstrap,
            "actor": actor.state_dict(),
            "critic": critic.state_dict(),
        },
        path,
    )
    print(
        f"a3c: non-finite update skipped (pid {os.getpid()}); rollout saved to {path}",
        file=sys.stderr,
        flush=True,
    )


class UpdateStats(NamedTuple):
    """Losses of one update (sums over the rollout's steps)."""

    policy_loss: float
    value_loss: float
    entropy: float


def a3c_update(
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: Sequence[float],
    bootstrap: float,
    actor: Actor,
    critic: Critic,
    shared: SharedModels,
    agent: AgentConfig,
    handoff: GradHandoff = copy_grads_to_shared,
) -> UpdateStats:
    """One A3C update from a rollout, applied to the shared networks.

    Args:
        obs: ``(T, obs_size)`` states ``s_0 .. s_{T-1}``.
        actions: ``(T, action_size)`` sampled, UNclipped actions (the log-prob is theirs).
        rewards: ``T`` rewards.
        bootstrap: ``V(s_T)``, or 0 if ``s_T`` is terminal.
    """
    returns_np = n_step_returns(rewards, bootstrap, agent.gamma)
    mean, var = actor(obs)
    dist = gaussian(mean, var)
    log_prob = dist.log_prob(actions).sum(-1)
    entropy = dist.entropy().sum(-1)
    values = critic(obs)
    adv = torch.as_tensor(advantages(returns_np, values.detach().numpy()), dtype=torch.float32)
    returns = torch.as_tensor(returns_np, dtype=torch.float32)
    policy_loss = -(log_prob * adv).sum() - agent.entropy_beta * entropy.sum()
    value_loss = agent.value_loss_coef * (returns - values).pow(2).sum()
    actor.zero_grad()
    critic.zero_grad()
    policy_loss.backward()
    value_loss.backward()
    if not _finite_update(policy_loss, value_loss, actor, critic):
        _dump_rollout(obs, actions, rewards, bootstrap, actor, critic)
        return UpdateStats(float("nan"), float("nan"), float("nan"))
    apply_gradients(actor, shared.actor, shared.actor_opt, agent.max_grad_norm, handoff)
    apply_gradients(critic, shared.critic, shared.critic_opt, agent.max_grad_norm, handoff)
    return UpdateStats(policy_loss.item(), value_loss.item(), entropy.detach().mean().item())


@dataclass
class _Episode:
    """Running statistics of the current episode."""

    steps: int = 0
    ret: float = 0.0
    speed_sum_kmh: float = 0.0
    collisions: int = 0
    sim_time_s: float = 0.0
    _colliding: bool = field(default=False, repr=False)

    def add(self, reward: float, info: dict[str, Any]) -> float:
        """Record one step; returns the simulated time it covered [s]."""
        missing = [k for k in REQUIRED_INFO_KEYS if k not in info]
        if missing:
            raise EnvContractError(f"env info lacks {missing} (needs {list(REQUIRED_INFO_KEYS)})")
        self.steps += 1
        self.ret += reward
        self.speed_sum_kmh += float(info["speed_kmh"])
        colliding = bool(info["collision"])
        self.collisions += int(colliding and not self._colliding)
        self._colliding = colliding
        sim_time = float(info["sim_time_s"])
        dt, self.sim_time_s = sim_time - self.sim_time_s, sim_time
        return dt

    def finish(
        self, slot: int, global_step: int, info: dict[str, Any], truncated: bool
    ) -> EpisodeDone:
        if info["collision"]:
            end = "collision"
        elif info["offroad"]:
            end = "offroad"
        else:
            end = "time_limit" if truncated else "terminated"
        return EpisodeDone(
            slot,
            global_step,
            self.steps,
            self.sim_time_s,
            self.ret,
            end,
            self.collisions,
            self.speed_sum_kmh / max(self.steps, 1),
        )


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
    torch.set_num_threads(1)
    try:
        _train_loop(spec, shared, counter, stop, queue)
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        fatal = isinstance(exc, (EnvContractError, SourceChangedError))
        queue.put(WorkerFailed(spec.slot, error, fatal))
        raise
    queue.put(WorkerExit(spec.slot, peak_rss_kb()))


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
    if spec.source_digest and (mine := source_digest()) != spec.source_digest:
        raise SourceChangedError(
            f"the sumo_rl_drive source changed since the trainer started (digest "
            f"{spec.source_digest}, now {mine}); stop and --resume to train on the new code"
        )
    agent = spec.agent
    torch.manual_seed(spec.seed)
    noise = torch.Generator().manual_seed(spec.seed)
    actor, critic = build_models(spec.obs_size, spec.action_size, agent)
    env = spec.env_factory(spec.seed)
    try:
        low, high = _check_spaces(env, spec)
        env.action_space.seed(spec.seed)
        obs, _ = env.reset(seed=spec.seed)
        if np.shape(obs) != (spec.obs_size,):
            raise EnvContractError(
                f"reset() returned obs of shape {np.shape(obs)}, expected ({spec.obs_size},)"
            )
        episode = _Episode()
        budget_left = True
        # If the trainer dies (kill -9) we are re-parented: stop. Its pid comes from the spec,
        # since the trainer may already be gone by the time this line runs.
        trainer_pid = spec.trainer_pid or os.getppid()
        while budget_left and not stop.value and os.getppid() == trainer_pid:
            sync_local(actor, shared.actor)
            sync_local(critic, shared.critic)
            obs_list: list[torch.Tensor] = []
            act_list: list[torch.Tensor] = []
            rewards: list[float] = []
            sim_dt, terminated, ended = 0.0, False, False
            for _ in range(agent.t_max):
                gstep = reserve_step(counter, spec.step_budget)
                if gstep is None:
                    budget_left = False
                    break
                obs_t = torch.as_tensor(obs, dtype=torch.float32)
                with torch.no_grad():
                    mean, var = actor(obs_t)
                    raw = mean + var.sqrt() * torch.randn(mean.shape, generator=noise)
                action = np.clip(raw.numpy(), low, high)
                obs, reward, terminated, truncated, info = env.step(action)
                if not (np.all(np.isfinite(obs)) and math.isfinite(float(reward))):
                    raise EnvContractError(f"env returned a non-finite obs or reward {reward!r}")
                obs_list.append(obs_t)
                act_list.append(raw)
                rewards.append(float(reward))
                sim_dt += episode.add(float(reward), info)
                if terminated or truncated:
                    queue.put(episode.finish(spec.slot, gstep, info, bool(truncated)))
                    ended = True
                    break
            if rewards:
                with torch.no_grad():
                    v_last = float(critic(torch.as_tensor(obs, dtype=torch.float32)))
                batch = torch.stack(obs_list)
                for net in (shared.actor, shared.critic):
                    if net.obs_norm is not None:  # for the next rollouts; this one keeps its own
                        net.obs_norm.update(batch)
                a3c_update(
                    batch,
                    torch.stack(act_list),
                    rewards,
                    bootstrap_value(bool(terminated), v_last),
                    actor,
                    critic,
                    shared,
                    agent,
                )
                queue.put(RolloutDone(spec.slot, len(rewards), sim_dt))
            if ended:
                obs, _ = env.reset()
                episode = _Episode()
    finally:
        env.close()


Message = RolloutDone | EpisodeDone | WorkerExit | WorkerFailed


class WorkerPool:
    """Trainer-side handle on the worker processes: start, collect, reap, replace, stop.

    Each process gets its own queue, so a worker killed while writing cannot jam the
    others' queues. A worker that dies (non-zero exit, killed) before the step budget is
    logged on stderr and replaced by a process with a fresh seed (its slot's launch count
    goes up), at most ``max_restarts`` times per session.
    """

    def __init__(
        self,
        ctx: Any,
        spec: WorkerSpec,
        run_seed: int,
        shared: SharedModels,
        counter: Counter,
        stop: Flag,
        launches: list[int],
        max_restarts: int,
        join_timeout_s: float,
    ) -> None:
        self._ctx = ctx
        self._spec = spec  # template; slot and seed are set per launch
        self._run_seed = run_seed
        self._shared = shared
        self._counter = counter
        self._stop = stop
        self.launches = launches
        self.restarts = 0
        self._max_restarts = max_restarts
        self._join_timeout_s = join_timeout_s
        self._procs: dict[int, Any] = {}
        self._queues: dict[int, Any] = {}
        self._errors: dict[int, WorkerFailed] = {}
        self._budget_reached_at: float | None = None
        self._terminated: set[int] = set()  # pids sent SIGTERM after the join timeout

    def start(self, slot: int) -> None:
        """Launch a process for ``slot`` (seed from run seed, slot and launch count)."""
        seed = derive_seed(self._run_seed, slot, self.launches[slot])
        self.launches[slot] += 1
        spec = dataclasses.replace(self._spec, slot=slot, seed=seed)
        queue = self._ctx.Queue()
        proc = self._ctx.Process(
            target=run_worker,
            name=f"a3c-worker-{slot}",
            daemon=True,
            args=(spec, self._shared, self._counter, self._stop, queue),
        )
        proc.start()
        self._procs[slot], self._queues[slot] = proc, queue

    def start_all(self, workers: int) -> None:
        for slot in range(workers):
            self.start(slot)

    def pids(self) -> dict[int, int]:
        """``slot -> pid`` of the live worker processes."""
        return {s: p.pid for s, p in self._procs.items() if p.exitcode is None}

    def all_done(self) -> bool:
        return not self._procs

    def poll(self) -> list[Message]:
        """Collect every queued message, then reap (and replace) dead workers."""
        messages = [m for slot in list(self._queues) for m in self._drain(slot)]
        for slot, proc in list(self._procs.items()):
            if proc.exitcode is not None:
                messages += self._drain(slot, wait_s=0.2)  # its last messages, then close
                self._reap(slot, proc)
        return messages

    def _drain(self, slot: int, wait_s: float = 0.0) -> list[Message]:
        """Queued messages of ``slot``; ``wait_s`` > 0 waits that long for stragglers
        (``get_nowait`` can miss data still in the pipe of a process that just exited)."""
        out: list[Message] = []
        while True:
            try:
                queue = self._queues[slot]
                msg = queue.get(timeout=wait_s) if wait_s > 0 else queue.get_nowait()
            except (Empty, EOFError, OSError):
                return out
            if isinstance(msg, WorkerFailed):
                self._errors[slot] = msg
            out.append(msg)

    def _reap(self, slot: int, proc: Any) -> None:
        code, pid = proc.exitcode, proc.pid
        proc.join()
        proc.close()
        self._queues.pop(slot).close()
        del self._procs[slot]
        if code == 0 or pid in self._terminated:
            return  # finished, or a straggler we terminated after the budget
        err = self._errors.pop(slot, None)
        why = err.error if err else (f"killed by signal {-code}" if code < 0 else f"exit {code}")
        _log(f"worker {slot} (pid {pid}) died: {why}")
        self._unstick_counter()
        if err is not None and err.fatal:
            raise TrainingError(f"worker {slot}: {err.error}")
        if self._stop.value or self._counter_value() >= self._spec.step_budget:
            return
        if self.restarts >= self._max_restarts:
            raise TrainingError(
                f"workers died {self.restarts + 1} times; giving up (last: worker {slot}, {why})"
            )
        self.restarts += 1
        self.start(slot)
        _log(f"worker {slot} replaced (pid {self._procs[slot].pid})")

    def _counter_value(self) -> int:
        return int(self._counter.get_obj().value)  # lock-free read

    def _unstick_counter(self) -> None:
        """Release the step counter's lock if the dead worker died holding it."""
        lock = self._counter.get_lock()
        if lock.acquire(timeout=2.0):
            lock.release()
            return
        _log("the dead worker held the step counter's lock; releasing it")
        lock.release()

    def enforce_join_timeout(self, now: float) -> None:
        """Once the budget is reached, terminate workers still alive after the join timeout."""
        if self._counter_value() < self._spec.step_budget:
            return
        if self._budget_reached_at is None:
            self._budget_reached_at = now
            return
        waited = now - self._budget_reached_at
        for slot, proc in self._procs.items():
            if proc.exitcode is not None or waited <= self._join_timeout_s:
                continue
            if proc.pid not in self._terminated:
                _log(f"worker {slot} (pid {proc.pid}) still running; terminating it")
                proc.terminate()
                self._terminated.add(proc.pid)
            elif waited > 2 * self._join_timeout_s:
                proc.kill()  # it ignored SIGTERM

    def shutdown(self, timeout_s: float) -> None:
        """Stop every worker: set the stop flag, wait ``timeout_s``, terminate, then kill."""
        self._stop.value = 1
        deadline = time.monotonic() + timeout_s
        while any(p.exitcode is None for p in self._procs.values()):
            if time.monotonic() > deadline:
                break
            for slot in list(self._queues):
                self._drain(slot)  # a full pipe would block a worker's exit
            time.sleep(0.02)
        for proc in self._procs.values():
            if proc.exitcode is None:
                proc.terminate()
                proc.join(2.0)
            if proc.exitcode is None:
                proc.kill()
            proc.join()
            proc.close()
        for queue in self._queues.values():
            queue.close()
        self._procs.clear()
        self._queues.clear()


def _log(message: str) -> None:
    print(f"a3c: {message}", file=sys.stderr, flush=True)
