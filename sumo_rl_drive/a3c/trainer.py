"""The A3C trainer: shared networks, worker processes, reports, checkpoints, faults.

``train(TrainConfig(...))`` builds the shared actor/critic and their SharedRMSprop
optimizers in shared memory, starts one process per worker (``spawn`` by default: the
SUMO env imports libsumo, which must not be forked), and supervises them. It is the only
writer of ``config.yaml``, ``episodes.csv``, ``progress.csv`` and ``checkpoint.pt`` in
``out_dir``. A worker that dies is logged on stderr and replaced; non-finite shared weights
stop the run with :class:`TrainingError` and leave the last checkpoint as it was.

The trainer builds one env with ``env_factory(seed)`` to read its spaces and closes it
without calling ``reset`` (so an env should start its simulator in ``reset``, not
``__init__``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np
import torch
import torch.multiprocessing as mp
import yaml
from tqdm import tqdm

from sumo_rl_drive.a3c.checkpoint import (
    CHECKPOINT_NAME,
    Checkpoint,
    Progress,
    all_finite,
    read_checkpoint,
    restore_shared,
    save_checkpoint,
)
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop
from sumo_rl_drive.a3c.worker import (
    EnvFactory,
    EpisodeDone,
    Message,
    RolloutDone,
    SharedModels,
    WorkerExit,
    WorkerPool,
    WorkerSpec,
)
from sumo_rl_drive.errors import CheckpointError, ConfigError, TrainingError
from sumo_rl_drive.provenance import source_digest
from sumo_rl_drive.report.csv_log import (
    EPISODE_COLUMNS,
    EPISODES_NAME,
    PROGRESS_COLUMNS,
    PROGRESS_NAME,
    TrainingReport,
    last_value,
    repair_csv,
)

CONFIG_NAME = "config.yaml"
_POLL_S = 0.05  # supervision period [s]
_FINITE_CHECK_S = 1.0  # period of the NaN/inf check of the shared model [s]
_NAN_CONFIRMATIONS = 3  # re-reads, _POLL_S apart, before non-finite weights stop a run


@dataclass(frozen=True)
class TrainerStatus:
    """What the ``monitor`` hook receives on every supervision tick (trainer process)."""

    global_step: int
    steps: int  # the budget
    worker_pids: Mapping[int, int]  # worker slot -> pid of its live process
    worker_restarts: int


@dataclass(frozen=True)
class TrainConfig:
    """One training run. ``env_factory(seed)`` must be picklable (module-level or partial)."""

    env_factory: EnvFactory
    agent: AgentConfig
    out_dir: Path
    steps: int  # global step budget, in total (a resumed run stops at the same budget)
    workers: int = 2
    seed: int = 0
    resume: bool = False
    init_from: Path | None = None  # a fresh run starts from this checkpoint's weights
    resolved_config: Mapping[str, Any] = field(default_factory=dict)  # into config.yaml
    progress: bool = False  # tqdm bar on stderr and a final summary line on stdout
    start_method: Literal["spawn", "forkserver"] = "spawn"
    join_timeout_s: float = 30.0  # after the budget, wait this long, then terminate [s]
    max_worker_restarts: int = 10  # replacements allowed per session before giving up
    monitor: Callable[[TrainerStatus], None] | None = None  # called every tick (~50 ms)

    def __post_init__(self) -> None:
        checks = [
            (self.steps >= 1, "steps", "an integer >= 1"),
            (self.workers >= 1, "workers", "an integer >= 1"),
            (self.seed >= 0, "seed", "an integer >= 0"),
            (
                self.start_method in ("spawn", "forkserver"),
                "start_method",
                "'spawn' or 'forkserver'",
            ),
            (self.join_timeout_s > 0, "join_timeout_s", "> 0"),
            (self.max_worker_restarts >= 0, "max_worker_restarts", ">= 0"),
            (
                not (self.resume and self.init_from is not None),
                "init_from",
                "unset on resume (the run's own checkpoint is used)",
            ),
        ]
        for ok, name, allowed in checks:
            if not ok:
                raise ConfigError(
                    f"TrainConfig: field '{name}' must be {allowed}, got {getattr(self, name)!r}"
                )
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        if self.init_from is not None:
            object.__setattr__(self, "init_from", Path(self.init_from))


@dataclass(frozen=True)
class TrainSummary:
    """Outcome of :func:`train`. Cumulative figures include the sessions before a resume."""

    out_dir: Path
    checkpoint: Path
    global_step: int
    episodes: int
    sim_time_s: float  # cumulative simulated time [s]
    wall_time_s: float  # cumulative wall time [s]
    steps_per_s: float  # this session, from its first to its last env step [steps/s]
    mean_return: float | None  # mean of this session's last (up to) 100 episode returns
    collisions_per_1000s: float | None  # cumulative, per 1000 s simulated
    worker_restarts: int
    worker_peak_rss_mb: tuple[float, ...]  # per worker process that exited normally [MiB]


def train(config: TrainConfig) -> TrainSummary:
    """Train, or resume, until ``config.steps`` global steps (module docstring has the rest).

    Raises:
        ConfigError: bad env spaces, or ``out_dir`` holds a run and ``resume`` is false.
        CheckpointError: the checkpoint to resume or to start from (``init_from``) is
            missing, corrupt or does not fit the env and the agent's networks.
        TrainingError: non-finite shared weights, or workers keep dying.
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the trainer only supervises; idle threads would spin
    try:
        return _train(config)
    finally:
        torch.set_num_threads(threads)  # leave the caller's process as it was


def _train(config: TrainConfig) -> TrainSummary:
    obs_size, action_size = _env_sizes(config.env_factory, config.seed)
    ckpt = _checkpoint_to_resume(config, obs_size, action_size)
    shared = _build_shared(config.agent, obs_size, action_size, config.seed)
    start, launches = Progress(), [0] * config.workers
    init_record = None
    if config.init_from is not None:  # weights and optimizer statistics; counters from 0
        init = _checked(config.init_from, config, obs_size, action_size)
        restore_shared(init, shared, where=str(config.init_from))
        init_record = {
            "file": str(config.init_from.resolve()),
            "sha256": hashlib.sha256(config.init_from.read_bytes()).hexdigest(),
            "global_step": init.progress.global_step,
        }
    if ckpt is not None:
        init_record = _previous_init_record(config.out_dir)
        restore_shared(ckpt, shared, where=str(config.out_dir / CHECKPOINT_NAME))
        start = _repair_reports(config.out_dir, ckpt.progress)
        launches = list(ckpt.worker_launches)
        launches += [0] * max(0, config.workers - len(launches))
    _write_run_config(config, obs_size, action_size, start.global_step, init_record)
    return _Session(config, shared, obs_size, action_size, start, launches).run()


def _env_sizes(env_factory: EnvFactory, seed: int) -> tuple[int, int]:
    """``(obs_size, action_size)`` of the env, which must fit the learner (else ConfigError)."""
    env = env_factory(seed)
    try:
        obs, act = env.observation_space, env.action_space
    finally:
        env.close()
    if not isinstance(obs, gymnasium.spaces.Box) or len(obs.shape) != 1:
        raise ConfigError(f"env: observation space must be a 1-D Box, got {obs}")
    if not isinstance(act, gymnasium.spaces.Box) or len(act.shape) != 1:
        raise ConfigError(f"env: action space must be a 1-D Box in [-1, 1], got {act}")
    return int(obs.shape[0]), int(act.shape[0])


def _checkpoint_to_resume(
    config: TrainConfig, obs_size: int, action_size: int
) -> Checkpoint | None:
    out = config.out_dir
    out.mkdir(parents=True, exist_ok=True)
    path = out / CHECKPOINT_NAME
    if not config.resume:
        existing = [p.name for p in (path, out / EPISODES_NAME, out / PROGRESS_NAME) if p.exists()]
        if existing:
            raise ConfigError(
                f"{out}: already holds a run ({', '.join(existing)}); "
                "pass resume=True or choose a new out_dir"
            )
        return None
    return _checked(path, config, obs_size, action_size)


def _checked(path: Path, config: TrainConfig, obs_size: int, action_size: int) -> Checkpoint:
    """The checkpoint at ``path`` if its networks fit the env and the agent config."""
    ckpt = read_checkpoint(path)
    if (ckpt.obs_size, ckpt.action_size) != (obs_size, action_size):
        raise CheckpointError(
            f"{path}: made for obs/action sizes {ckpt.obs_size}/"
            f"{ckpt.action_size}, the env has {obs_size}/{action_size}"
        )
    if ckpt.agent.hidden_sizes != config.agent.hidden_sizes:
        raise CheckpointError(
            f"{path}: hidden sizes {list(ckpt.agent.hidden_sizes)}, the agent "
            f"config has {list(config.agent.hidden_sizes)}"
        )
    old, new = ckpt.agent.model_dump(), config.agent.model_dump()
    changed = [k for k in new if old.get(k) != new[k]]
    if changed:
        print(f"a3c: starting from {path} with changed agent fields {changed}", file=sys.stderr)
    return ckpt


def _previous_init_record(out: Path) -> Any:
    """The ``init_from`` record of the run being resumed (None if it started fresh)."""
    try:
        doc = yaml.safe_load((out / CONFIG_NAME).read_text(encoding="utf-8"))
        return doc["train"]["init_from"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def _repair_reports(out: Path, progress: Progress) -> Progress:
    """Cut both CSVs back to the checkpoint's global step; continue the episode numbering."""
    try:
        repair_csv(out / EPISODES_NAME, EPISODE_COLUMNS, progress.global_step)
        repair_csv(out / PROGRESS_NAME, PROGRESS_COLUMNS, progress.global_step)
    except ValueError as exc:
        raise CheckpointError(f"cannot resume: {exc}") from exc
    last = last_value(out / EPISODES_NAME, "episode")
    episodes = max(progress.episodes, int(last) if last else 0)
    return dataclasses.replace(progress, episodes=episodes)


def _build_shared(agent: AgentConfig, obs_size: int, action_size: int, seed: int) -> SharedModels:
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        actor, critic = build_models(obs_size, action_size, agent)
    actor.share_memory()
    critic.share_memory()
    alpha, eps = agent.rmsprop_alpha, agent.rmsprop_eps
    return SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), agent.lr_actor, alpha, eps).share_memory(),
        SharedRMSprop(critic.parameters(), agent.lr_critic, alpha, eps).share_memory(),
    )


def _write_run_config(
    config: TrainConfig,
    obs_size: int,
    action_size: int,
    start_step: int,
    init_record: Mapping[str, Any] | None,
) -> None:
    """``config.yaml``: the caller's resolved config plus agent, run settings and versions."""
    factory = config.env_factory
    func = getattr(factory, "func", factory)  # functools.partial -> the wrapped function
    versions = config.resolved_config.get("versions")
    caller_versions = _plain(versions) if isinstance(versions, Mapping) else {}
    doc = {
        **_plain(dict(config.resolved_config)),
        "agent": config.agent.model_dump(mode="json"),
        "train": {
            "steps": config.steps,
            "workers": config.workers,
            "seed": config.seed,
            "resume": config.resume,
            "resumed_from_step": start_step,
            "init_from": init_record,  # file, sha256 and global step of the weights started from
            "start_method": config.start_method,
            "out_dir": str(config.out_dir),
        },
        "env": {
            "factory": f"{getattr(func, '__module__', '?')}."
            f"{getattr(func, '__qualname__', type(func).__name__)}",
            "obs_size": obs_size,
            "action_size": action_size,
        },
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "numpy": np.__version__,
            "gymnasium": gymnasium.__version__,
            **caller_versions,
        },
    }
    path = config.out_dir / CONFIG_NAME
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(yaml.safe_dump(_plain(doc), sort_keys=False), encoding="utf-8")
    tmp.replace(path)


def _plain(obj: Any) -> Any:
    """``obj`` with containers as dicts/lists and leaves YAML can represent (else ``str``)."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, bool | float) or type(obj) is int:
        return obj
    return str(obj)  # also turns str subclasses such as torch's version into str


class _Session:
    """One call of :func:`train`: the supervision loop, reports and checkpoints."""

    def __init__(
        self,
        config: TrainConfig,
        shared: SharedModels,
        obs_size: int,
        action_size: int,
        start: Progress,
        launches: list[int],
    ) -> None:
        self.config = config
        self.shared = shared
        self.sizes = (obs_size, action_size)
        self.start = start
        self.ckpt_path = config.out_dir / CHECKPOINT_NAME
        self.t0 = time.perf_counter()
        ctx = mp.get_context(config.start_method)
        self.counter = ctx.Value("q", start.global_step, lock=ctx.Lock())
        self.stop = ctx.RawValue("b", 0)
        spec = WorkerSpec(
            0,
            0,
            config.env_factory,
            config.agent,
            obs_size,
            action_size,
            config.steps,
            trainer_pid=os.getpid(),
            source_digest=source_digest(),
        )
        self.pool = WorkerPool(
            ctx,
            spec,
            config.seed,
            shared,
            self.counter,
            self.stop,
            launches,
            config.max_worker_restarts,
            config.join_timeout_s,
        )
        self.report = TrainingReport(
            config.out_dir,
            config.agent.report_every,
            global_step=start.global_step,
            episodes=start.episodes,
            collisions=start.collisions,
            sim_time_s=start.sim_time_s,
            wall_clock=self._wall_time,
        )
        self.next_ckpt = self._next_multiple(start.global_step, config.agent.checkpoint_every)
        # what the checkpoint on disk records (global step, episodes, collisions, sim time)
        self.last_saved = (start.global_step, start.episodes, start.collisions, start.sim_time_s)
        self.peak_rss_kb: list[int] = []
        self.first_step_t: float | None = None
        self.last_step_t = self.t0
        self.seen_step = start.global_step
        self.last_finite_check = 0.0  # perf_counter time of the last NaN check [s]

    @staticmethod
    def _next_multiple(step: int, every: int) -> int:
        return (step // every + 1) * every

    def _wall_time(self) -> float:
        return self.start.wall_time_s + time.perf_counter() - self.t0

    def _global_step(self) -> int:
        return int(self.counter.get_obj().value)  # lock-free read

    def run(self) -> TrainSummary:
        cfg = self.config
        bar = tqdm(
            total=cfg.steps,
            initial=self.start.global_step,
            unit="step",
            disable=not cfg.progress,
            dynamic_ncols=True,
            smoothing=0.1,
        )
        try:
            if not self.ckpt_path.exists():  # so that --resume works from the very start
                self._save(self.start.global_step)
            if self.start.global_step < cfg.steps:
                self.pool.start_all(cfg.workers)
            while not self._tick(bar):
                time.sleep(_POLL_S)
            gstep = self._global_step()
            self._check_finite(gstep)
            self.report.final_report(gstep)
            # also when the periodic checkpoint already took this step: rollouts that ended
            # just before the budget may have been reported after it
            if self._counts(gstep) != self.last_saved or not self.ckpt_path.exists():
                self._save(gstep)
        except KeyboardInterrupt:
            self._save_on_stop("interrupted")
            raise
        except TrainingError:
            self._save_on_stop("stopped by the error below")
            raise
        finally:
            self.pool.shutdown(timeout_s=cfg.join_timeout_s)
            self.report.close()
            bar.close()
        return self._summary(gstep)

    def _tick(self, bar: Any) -> bool:
        """One supervision step; True when every worker has finished."""
        cfg = self.config
        for msg in self.pool.poll():
            self._handle(msg)
        gstep, now = self._global_step(), time.perf_counter()
        if gstep > self.seen_step:
            self.first_step_t = self.first_step_t or now
            self.last_step_t, self.seen_step = now, gstep
        if now - self.last_finite_check >= _FINITE_CHECK_S:
            self._check_finite(gstep)
            self.last_finite_check = now
        # the row at the budget waits for final_report: the workers' last rollouts may
        # still be on their way when the step counter reaches it
        if self.report.maybe_report(min(gstep, cfg.steps - 1)) and self.report.last_row is not None:
            row = self.report.last_row
            bar.set_postfix(
                ret=row["mean_return"], col_1000s=row["collisions_per_1000s"], refresh=False
            )
        if gstep >= self.next_ckpt:
            self._save(gstep)
            self.next_ckpt = self._next_multiple(gstep, cfg.agent.checkpoint_every)
        bar.update(gstep - bar.n)  # a no-op when the bar is disabled
        if cfg.monitor is not None:
            cfg.monitor(TrainerStatus(gstep, cfg.steps, self.pool.pids(), self.pool.restarts))
        if self.pool.all_done():
            return True
        self.pool.enforce_join_timeout(now)
        return False

    def _handle(self, msg: Message) -> None:
        if isinstance(msg, EpisodeDone):
            self.report.episode(
                worker=msg.slot,
                global_step=msg.global_step,
                steps=msg.steps,
                sim_time_s=msg.sim_time_s,
                ret=msg.ret,
                end=msg.end,
                collisions=msg.collisions,
                mean_speed_kmh=msg.mean_speed_kmh,
            )
        elif isinstance(msg, RolloutDone):
            self.report.add_sim_time(msg.sim_time_s)
        elif isinstance(msg, WorkerExit) and msg.peak_rss_kb >= 0:
            self.peak_rss_kb.append(msg.peak_rss_kb)

    def _finite(self) -> bool:
        return all_finite(self.shared.actor) and all_finite(self.shared.critic)

    def _check_finite(self, gstep: int) -> None:
        if self._finite():
            return
        # Belt and braces (all_finite reads private copies): stop only on a lasting one.
        for _ in range(_NAN_CONFIRMATIONS):
            time.sleep(_POLL_S)
            if self._finite():
                print(f"a3c: transient non-finite read at step {gstep} ignored", file=sys.stderr)
                return
        self.stop.value = 1
        copies = [
            (f"{net}.{name}", torch.isfinite(p.detach().clone()))  # see all_finite
            for net, model in (("actor", self.shared.actor), ("critic", self.shared.critic))
            for name, p in model.named_parameters()
        ]
        bad = [f"{n} ({int((~ok).sum())} of {ok.numel()})" for n, ok in copies if not ok.all()]
        raise TrainingError(
            f"shared model has non-finite weights at global step {gstep} in {', '.join(bad)}; "
            f"last good checkpoint: {self.ckpt_path} (step "
            f"{self.last_saved[0]})"
        )

    def _counts(self, gstep: int) -> tuple[int, int, int, float]:
        """What a checkpoint at ``gstep`` records, wall time aside."""
        r = self.report
        return gstep, r.episodes, r.collisions, r.sim_time_s

    def _save(self, gstep: int) -> None:
        progress = Progress(*self._counts(gstep), self._wall_time())
        try:
            save_checkpoint(
                self.ckpt_path,
                self.shared,
                self.config.agent,
                *self.sizes,
                progress=progress,
                seed=self.config.seed,
                worker_launches=tuple(self.pool.launches),
            )
        except TrainingError:
            self._check_finite(gstep)  # turned non-finite since the last check: say so
            raise
        self.last_saved = self._counts(gstep)

    def _save_on_stop(self, why: str) -> None:
        """After Ctrl-C or a fatal error, keep the steps since the last checkpoint, unless
        the weights are not finite (then the last good checkpoint stays as it is)."""
        self.pool.shutdown(timeout_s=5.0)
        if self._finite():
            self._save(self._global_step())
            print(f"a3c: {why}; checkpoint saved to {self.ckpt_path}", file=sys.stderr)

    def _summary(self, gstep: int) -> TrainSummary:
        session_steps = gstep - self.start.global_step
        span = self.last_step_t - self.first_step_t if self.first_step_t else 0.0
        r = self.report
        summary = TrainSummary(
            out_dir=self.config.out_dir,
            checkpoint=self.ckpt_path,
            global_step=gstep,
            episodes=r.episodes,
            sim_time_s=r.sim_time_s,
            wall_time_s=self._wall_time(),
            steps_per_s=session_steps / span if span > 0 else 0.0,
            mean_return=r.recent_mean_return(),
            collisions_per_1000s=r.cumulative_collision_rate(),
            worker_restarts=self.pool.restarts,
            worker_peak_rss_mb=tuple(kb / 1024.0 for kb in self.peak_rss_kb),
        )
        if self.config.progress:
            print(_summary_line(summary, session_steps), flush=True)
        return summary


def _summary_line(s: TrainSummary, session_steps: int) -> str:
    ret = "n/a" if s.mean_return is None else f"{s.mean_return:.2f}"
    col = "n/a" if s.collisions_per_1000s is None else f"{s.collisions_per_1000s:.2f}"
    return (
        f"a3c: {s.global_step} global steps ({session_steps} this session, "
        f"{s.steps_per_s:.0f} steps/s), {s.episodes} episodes, {s.sim_time_s:.0f} s "
        f"simulated, mean return {ret}, {col} collisions/1000 s, {s.worker_restarts} "
        f"worker restarts; checkpoint {s.checkpoint}"
    )
