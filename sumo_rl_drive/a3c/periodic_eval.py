"""Evaluation during training: the current weights, on fixed seeds, every N global steps.

The trainer hands a snapshot of the shared networks to an :data:`Evaluator` (a picklable
callable given by the caller: this package's learner knows no env) that runs in its own
spawned process, so training goes on meanwhile; at most one evaluation runs at a time.
Each result is a row per scenario in ``evaluations.csv``; when an evaluation beats the
best so far, its snapshot becomes ``best.pt`` (atomically).

Best, by :func:`score`: the smallest share of the evaluated episodes ending in a collision
or off the road, then the highest mean return (the mean over the scenarios of their mean
returns). A tie keeps the earlier snapshot.
"""

from __future__ import annotations

import dataclasses
import signal
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.checkpoint import write_payload
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.tensorboard import ScalarStream
from sumo_rl_drive.report.csv_log import CsvLog


@dataclass(frozen=True)
class EvalResult:
    """One scenario's figures from one evaluation (the deterministic policy)."""

    scenario: str
    episodes: int
    mean_return: float
    collisions: int  # episodes ended by a collision
    offroad: int  # episodes ended off the road
    collisions_per_1000s: float  # per 1000 s simulated
    mean_speed_kmh: float


Evaluator = Callable[[dict[str, torch.Tensor], AgentConfig, int, int], Sequence[EvalResult]]
"""``evaluator(actor_state_dict, agent, obs_size, action_size) -> results``, picklable."""


@dataclass(frozen=True)
class EvaluationRow:
    """One row of ``evaluations.csv``: :class:`EvalResult` at a global step."""

    global_step: int
    scenario: str
    episodes: int
    mean_return: float
    collisions: int
    offroad: int
    collisions_per_1000s: float
    mean_speed_kmh: float
    wall_time_s: float

    def row(self) -> dict[str, object]:
        return dataclasses.asdict(self)


EVALUATION_COLUMNS = tuple(f.name for f in dataclasses.fields(EvaluationRow))
"""``evaluations.csv``'s columns."""


@dataclass(frozen=True)
class PeriodicEvaluation:
    """Evaluate every ``every`` global steps (and at the end of the run) with ``evaluator``."""

    evaluator: Evaluator
    every: int

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ValueError(f"PeriodicEvaluation.every must be >= 1, got {self.every}")


def score(results: Sequence[EvalResult | EvaluationRow]) -> tuple[float, float]:
    """Lower is better: (the share of the episodes that ended in a collision or off the
    road, minus the mean of the scenarios' mean returns). A share, so that evaluations with
    other episode counts (a resumed run's new settings) still compare."""
    bad = sum(r.collisions + r.offroad for r in results)
    episodes = max(sum(r.episodes for r in results), 1)
    return bad / episodes, -sum(r.mean_return for r in results) / max(len(results), 1)


FINAL_WAIT_S = 900.0  # the longest the end of a run waits for an evaluation [s]


class EvaluationRunner:
    """The trainer's side: start evaluations, collect them, keep ``best.pt``."""

    def __init__(
        self,
        config: PeriodicEvaluation,
        out_dir: Path,
        agent: AgentConfig,
        sizes: tuple[int, int],
        start_step: int,
        ctx: Any,
        wall_clock: Callable[[], float],
        stream: ScalarStream | None = None,
    ) -> None:
        self._config, self._out, self._agent, self._sizes = config, out_dir, agent, sizes
        self._log = CsvLog(out_dir / output_files.EVALUATIONS, EVALUATION_COLUMNS)
        self._pool = ProcessPoolExecutor(  # the trainer handles Ctrl-C and stops it
            max_workers=1, mp_context=ctx, initializer=_ignore_sigint
        )
        # (global step, snapshot payload, wall time at the snapshot [s], the evaluation)
        self._pending: tuple[int, dict[str, Any], float, Future[Sequence[EvalResult]]] | None = None
        self.last_step, self.best = _previous(out_dir / output_files.EVALUATIONS)
        if not (out_dir / output_files.BEST).is_file():  # dropped on resume: the next is best
            self.best = None
        self.next_step = (start_step // config.every + 1) * config.every
        self.failed = False
        self._stream = stream
        self._wall_clock = wall_clock  # the run's cumulative wall time [s]

    def maybe_start(self, global_step: int, snapshot: Callable[[], dict[str, Any] | None]) -> None:
        """Start an evaluation of ``snapshot()`` (a checkpoint payload) if one is due."""
        if self.failed or self._pending is not None or global_step < self.next_step:
            return
        self.next_step = (global_step // self._config.every + 1) * self._config.every
        self._start(global_step, snapshot)

    def poll(self, wait: bool = False) -> None:
        """Write the finished evaluation's rows (with ``wait``: wait for it, at most
        :data:`FINAL_WAIT_S`)."""
        if self._pending is None or not (wait or self._pending[3].done()):
            return
        step, payload, wall_time_s, future = self._pending
        self._pending = None
        try:
            results = list(future.result(timeout=FINAL_WAIT_S if wait else None))
        except Exception as exc:  # the evaluation's process or env failed: training goes on
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            print(
                f"a3c: evaluation at step {step} failed ({first}); no more evaluations",
                file=sys.stderr,
            )
            self.failed = True
            return
        for r in results:
            row = EvaluationRow(step, **dataclasses.asdict(r), wall_time_s=round(wall_time_s, 3))
            self._log.write(row.row())
            if self._stream is not None:
                self._stream.write(f"eval/{r.scenario}", row.row())
        self.last_step = step
        if self.best is None or score(results) < self.best:
            self.best = score(results)
            write_payload(self._out / output_files.BEST, payload)

    def finish(self, global_step: int, snapshot: Callable[[], dict[str, Any] | None]) -> None:
        """At the end of the run: collect the running evaluation, then evaluate the final
        weights unless that step was just evaluated."""
        self.poll(wait=True)
        if not self.failed and self.last_step != global_step:
            self._start(global_step, snapshot)
            self.poll(wait=True)

    def close(self) -> None:
        """Stop the evaluation process (a running evaluation is abandoned) and the log."""
        for process in list((getattr(self._pool, "_processes", None) or {}).values()):
            process.terminate()  # shutdown() alone would wait for a running evaluation
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._log.close()

    def _start(self, global_step: int, snapshot: Callable[[], dict[str, Any] | None]) -> None:
        payload = snapshot()
        if payload is None:  # non-finite weights: the trainer's own check stops the run
            return
        actor = payload["actor"]
        future = self._pool.submit(self._config.evaluator, actor, self._agent, *self._sizes)
        self._pending = (global_step, payload, self._wall_clock(), future)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # terminate() ends it (not the trainer's stop)


def _previous(path: Path) -> tuple[int | None, tuple[float, float] | None]:
    """The last evaluated step and the best score of an (already repaired) evaluations.csv."""
    if not path.is_file():
        return None, None
    import pandas as pd  # here: the workers import this module and need no pandas

    table = pd.read_csv(path)
    if table.empty:
        return None, None
    best = min(
        score([EvaluationRow(**row) for row in group.to_dict("records")])
        for _, group in table.groupby("global_step")
    )
    return int(table["global_step"].max()), (float(best[0]), float(best[1]))
