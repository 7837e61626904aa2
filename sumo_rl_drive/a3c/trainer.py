"""The A3C trainer: shared networks, worker processes, reports, checkpoints, faults.

``train(TrainConfig(...))`` builds the shared actor/critic and their SharedRMSprop
optimizers in shared memory, starts one process per worker (``spawn`` by default: the
SUMO env imports libsumo, which must not be forked), and supervises them. It is the only
writer of the run folder's files (``config.yaml`` and
:data:`~sumo_rl_drive.output_files.RUN_OUTPUTS`; evaluations run in their own process and
their results come back to it), which it locks for the whole run. A worker that dies is
logged on stderr and replaced; non-finite shared weights stop the run with
:class:`TrainingError` and leave the last checkpoint as it was, and so does a write that
fails (a full disk, a folder turned read-only): the message says the step ``--resume``
will start from.

The trainer builds one env with ``env_factory(seed)`` to read its spaces and closes it
without calling ``reset`` (so an env should start its simulator in ``reset``, not
``__init__``).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium
import torch
import torch.multiprocessing as mp
from tqdm import tqdm

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c import run_folder
from sumo_rl_drive.a3c.backend import Backend, MpBackend
from sumo_rl_drive.a3c.checkpoint import (
    Progress,
    checkpoint_payload,
    restore_shared,
    save_checkpoint,
)
from sumo_rl_drive.a3c.episodes import EpisodeRecord
from sumo_rl_drive.a3c.messages import (
    Message,
    RolloutDone,
    WorkerEnded,
    WorkerExit,
    WorkerStarted,
)
from sumo_rl_drive.a3c.periodic_eval import EvaluationRunner
from sumo_rl_drive.a3c.run_stats import RunStatistics
from sumo_rl_drive.a3c.shared_models import SharedModels, build_shared_models
from sumo_rl_drive.a3c.tensorboard import ScalarStream
from sumo_rl_drive.a3c.train_config import TrainConfig, TrainerStatus, TrainSummary
from sumo_rl_drive.a3c.update import one_torch_thread
from sumo_rl_drive.a3c.worker import EnvFactory, WorkerSpec
from sumo_rl_drive.a3c.worker_log import WorkerLog
from sumo_rl_drive.errors import ConfigError, TrainingError
from sumo_rl_drive.provenance import source_digest

_POLL_S = 0.05  # supervision period [s]
_FINITE_CHECK_S = 1.0  # period of the NaN/inf check of the shared model [s]
_NAN_CONFIRMATIONS = 3  # re-reads, _POLL_S apart, before non-finite weights stop a run

__all__ = ["TrainConfig", "TrainSummary", "TrainerStatus", "summary_line", "train"]


def train(config: TrainConfig) -> TrainSummary:
    """Train, or resume, until ``config.steps`` global steps (module docstring has the rest).

    Raises:
        ConfigError: bad env spaces, ``out_dir`` is not a writable folder, holds a run and
            ``resume`` is false, or another trainer is using it.
        CheckpointError: the checkpoint to resume or to start from (``init_from``) is
            missing, corrupt or does not fit the env and the agent's networks.
        TrainingError: non-finite shared weights, workers keep dying, or a write into
            ``out_dir`` failed.
    """
    with one_torch_thread():  # the trainer only supervises; idle threads would spin
        return _train(config)


def _train(config: TrainConfig) -> TrainSummary:
    obs_size, action_size = _env_sizes(config.env_factory, config.seed)
    run_folder.check_run_folder(config.out_dir, config.resume, "out_dir", create=True)
    with run_folder.locked(config.out_dir):
        return _train_locked(config, obs_size, action_size)


def _train_locked(config: TrainConfig, obs_size: int, action_size: int) -> TrainSummary:
    ckpt = run_folder.checkpoint_to_resume(config, obs_size, action_size)
    shared = build_shared_models(config.agent, obs_size, action_size, config.seed)
    start, launches = Progress(), [0] * config.workers
    init_record = None
    if config.init_from is not None:  # weights and optimizer statistics; counters from 0
        init = run_folder.checked_checkpoint(config.init_from, config.agent, obs_size, action_size)
        restore_shared(init, shared, where=str(config.init_from))
        init_record = run_folder.init_record(config.init_from, init)
    ckpt_path = config.out_dir / output_files.CHECKPOINT
    if ckpt is not None:
        init_record = run_folder.previous_init_record(config.out_dir)
        restore_shared(ckpt, shared, where=str(ckpt_path))
        with _writing(config.out_dir, ckpt_path, ckpt.progress.global_step):
            start = run_folder.repair_reports(config.out_dir, ckpt.progress)
        launches = list(ckpt.worker_launches)
        launches += [0] * max(0, config.workers - len(launches))
    with _writing(config.out_dir / output_files.CONFIG, ckpt_path, start.global_step):
        run_folder.write_run_config(config, obs_size, action_size, start.global_step, init_record)
    with _writing(config.out_dir, ckpt_path, start.global_step):
        session = _Session(config, shared, obs_size, action_size, start, launches)
    return session.run()


class _WriteFailed(TrainingError):
    """A write into the run folder failed: the run stops, the checkpoint on disk stays."""


@contextmanager
def _writing(path: Path, ckpt_path: Path, saved_step: int) -> Iterator[None]:
    """Turn an :class:`OSError` of the block (writing ``path``) into one line that says
    where ``--resume`` will start: ``saved_step``, if ``ckpt_path`` is on disk."""
    try:
        yield
    except OSError as exc:
        where = exc.filename if exc.filename and path.is_dir() else path
        hint = (
            f"--resume will start from step {saved_step}"
            if ckpt_path.is_file()
            else "no checkpoint was saved, so there is nothing to --resume"
        )
        raise _WriteFailed(
            f"{where}: cannot write ({output_files.os_reason(exc)}); training stopped, {hint}"
        ) from exc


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


def _backend(
    config: TrainConfig,
    ctx: Any,
    spec: WorkerSpec,
    shared: SharedModels,
    global_step: int,
    launches: list[int],
) -> Backend:
    """The configured backend, around the session's models and counters."""
    if config.backend == "ray":
        from sumo_rl_drive.a3c.ray_backend import RayBackend

        return RayBackend(
            spec, config.seed, shared, global_step, launches, config.max_worker_restarts,
            config.workers, config.ray_address,
        )  # fmt: skip
    return MpBackend(
        ctx, spec, config.seed, shared, global_step, launches, config.max_worker_restarts,
        config.join_timeout_s,
    )  # fmt: skip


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
        self.sizes = (obs_size, action_size)
        self.start = start
        self.ckpt_path = config.out_dir / output_files.CHECKPOINT
        self.t0 = time.perf_counter()
        ctx = mp.get_context(config.start_method)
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
        self.backend = _backend(config, ctx, spec, shared, start.global_step, launches)
        self.stream = (
            ScalarStream(config.out_dir, start.global_step) if config.tensorboard else None
        )
        self.stats = RunStatistics(
            config.out_dir,
            config.agent.report_every,
            global_step=start.global_step,
            episodes=start.episodes,
            collisions=start.collisions,
            sim_time_s=start.sim_time_s,
            wall_clock=self._wall_time,
            stream=self.stream,
        )
        self.workers_log = WorkerLog(config.out_dir, self._wall_time)
        self.evals = (
            EvaluationRunner(
                config.evaluation,
                config.out_dir,
                config.agent,
                self.sizes,
                start.global_step,
                ctx,
                self._wall_time,
                self.stream,
            )
            if config.evaluation is not None
            else None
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
        return self.backend.global_step()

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
                self.backend.start_all(cfg.workers)
            while not self._tick(bar):
                time.sleep(_POLL_S)
            gstep = self._global_step()
            self._check_finite(gstep)
            with self._writing(self.config.out_dir / output_files.PROGRESS):
                self.stats.final_report(gstep)
            # also when the periodic checkpoint already took this step: rollouts that ended
            # just before the budget may have been reported after it
            if self._counts(gstep) != self.last_saved or not self.ckpt_path.exists():
                self._save(gstep)
            if self.evals is not None:  # the final weights too, for best.pt
                with self._writing(self.config.out_dir):
                    self.evals.finish(gstep, lambda: self._payload(gstep))
        except KeyboardInterrupt:
            self._save_on_stop("interrupted")
            raise
        except _WriteFailed:  # the folder cannot take more: keep the checkpoint on disk
            self.backend.shutdown(timeout_s=5.0)
            raise
        except TrainingError:
            self._save_on_stop("stopped by the error below")
            raise
        finally:
            self.backend.shutdown(timeout_s=cfg.join_timeout_s)
            for msg in self.backend.poll():  # the launches the shutdown ended
                if isinstance(msg, WorkerEnded):
                    self.workers_log.ended(msg)
            self.workers_log.close()
            self.stats.close()
            if self.evals is not None:
                self.evals.close()
            if self.stream is not None:
                self.stream.close()
            bar.close()
        return self._summary(gstep)

    def _tick(self, bar: Any) -> bool:
        """One supervision step; True when every worker has finished."""
        cfg = self.config
        for msg in self.backend.poll():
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
        with self._writing(cfg.out_dir / output_files.PROGRESS):
            reported = self.stats.maybe_report(min(gstep, cfg.steps - 1))
        if reported and self.stats.last_row is not None:
            row = self.stats.last_row
            bar.set_postfix(ret=row.mean_return, col_1000s=row.collisions_per_1000s, refresh=False)
        if self.evals is not None:
            with self._writing(cfg.out_dir):  # evaluations.csv or best.pt: the error names it
                self.evals.poll()
                self.evals.maybe_start(gstep, lambda: self._payload(gstep))
        if gstep >= self.next_ckpt:
            self._save(gstep)
            self.next_ckpt = self._next_multiple(gstep, cfg.agent.checkpoint_every)
        bar.update(gstep - bar.n)  # a no-op when the bar is disabled
        if cfg.monitor is not None:
            cfg.monitor(TrainerStatus(gstep, cfg.steps, self.backend.pids(), self.backend.restarts))
        if self.backend.all_done():
            return True
        self.backend.enforce_join_timeout(now)
        return False

    def _handle(self, msg: Message) -> None:
        if isinstance(msg, EpisodeRecord):
            with self._writing(self.config.out_dir / output_files.EPISODES):
                self.stats.episode(msg)
        elif isinstance(msg, RolloutDone):
            self.stats.add_rollout(msg.steps, msg.sim_time_s, msg.update)
        elif isinstance(msg, WorkerExit) and msg.peak_rss_kb >= 0:
            self.peak_rss_kb.append(msg.peak_rss_kb)
        elif isinstance(msg, WorkerStarted | WorkerEnded):
            with self._writing(self.config.out_dir / output_files.WORKERS):
                if isinstance(msg, WorkerStarted):
                    self.workers_log.started(msg)
                else:
                    self.workers_log.ended(msg)

    def _finite(self) -> bool:
        return self.backend.finite()

    def _check_finite(self, gstep: int) -> None:
        if self._finite():
            return
        # Belt and braces (all_finite reads private copies): stop only on a lasting one.
        for _ in range(_NAN_CONFIRMATIONS):
            time.sleep(_POLL_S)
            if self._finite():
                print(f"a3c: transient non-finite read at step {gstep} ignored", file=sys.stderr)
                return
        self.backend.request_stop()
        models = self.backend.models()
        copies = [
            (f"{net}.{name}", torch.isfinite(p.detach().clone()))  # see all_finite
            for net, model in (("actor", models.actor), ("critic", models.critic))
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
        r = self.stats
        return gstep, r.episodes, r.collisions, r.sim_time_s

    def _writing(self, path: Path) -> Any:
        """:func:`_writing` for a write of this session (the checkpoint's step on disk)."""
        return _writing(path, self.ckpt_path, self.last_saved[0])

    def _payload(self, gstep: int) -> dict[str, Any] | None:
        """A checkpoint payload of the shared networks now (None if not finite)."""
        progress = Progress(*self._counts(gstep), self._wall_time())
        return checkpoint_payload(
            self.backend.models(),
            self.config.agent,
            *self.sizes,
            progress,
            self.config.seed,
            tuple(self.backend.launches),
        )

    def _save(self, gstep: int) -> None:
        progress = Progress(*self._counts(gstep), self._wall_time())
        try:
            with self._writing(self.ckpt_path):
                save_checkpoint(
                    self.ckpt_path,
                    self.backend.models(),
                    self.config.agent,
                    *self.sizes,
                    progress=progress,
                    seed=self.config.seed,
                    worker_launches=tuple(self.backend.launches),
                )
        except _WriteFailed:
            raise
        except TrainingError:
            self._check_finite(gstep)  # turned non-finite since the last check: say so
            raise
        self.last_saved = self._counts(gstep)

    def _save_on_stop(self, why: str) -> None:
        """After Ctrl-C or a fatal error, keep the steps since the last checkpoint, unless
        the weights are not finite (then the last good checkpoint stays as it is)."""
        self.backend.shutdown(timeout_s=5.0)
        if self._finite():
            self._save(self._global_step())
            print(f"a3c: {why}; checkpoint saved to {self.ckpt_path}", file=sys.stderr)

    def _summary(self, gstep: int) -> TrainSummary:
        session_steps = gstep - self.start.global_step
        span = self.last_step_t - self.first_step_t if self.first_step_t else 0.0
        r = self.stats
        summary = TrainSummary(
            out_dir=self.config.out_dir,
            checkpoint=self.ckpt_path,
            global_step=gstep,
            session_steps=session_steps,
            episodes=r.episodes,
            sim_time_s=r.sim_time_s,
            wall_time_s=self._wall_time(),
            steps_per_s=session_steps / span if span > 0 else 0.0,
            mean_return=r.recent_mean_return(),
            collisions_per_1000s=r.cumulative_collision_rate(),
            worker_restarts=self.backend.restarts,
            worker_peak_rss_mb=tuple(kb / 1024.0 for kb in self.peak_rss_kb),
        )
        if self.config.progress:
            print(summary_line(summary), flush=True)
        return summary


def summary_line(s: TrainSummary) -> str:
    """The one-line summary of a run (printed after the progress bar, and by ``train
    --no-progress``)."""
    ret = "n/a" if s.mean_return is None else f"{s.mean_return:.2f}"
    col = "n/a" if s.collisions_per_1000s is None else f"{s.collisions_per_1000s:.2f}"
    return (
        f"a3c: {s.global_step} global steps ({s.session_steps} this session, "
        f"{s.steps_per_s:.0f} steps/s), {s.episodes} episodes, {s.sim_time_s:.0f} s "
        f"simulated, mean return {ret}, {col} collisions/1000 s, {s.worker_restarts} "
        f"worker restarts; checkpoint {s.checkpoint}"
    )
