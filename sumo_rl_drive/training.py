"""``sumo-rl-drive train``: the A3C learner on the SUMO highway env.

This module joins the scenario (env) side and the learner side: a picklable env factory
that each worker process calls to build its own env (its own libsumo), and the resolved
configuration written next to the reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium

from sumo_rl_drive.a3c.backend import BackendName
from sumo_rl_drive.a3c.periodic_eval import PeriodicEvaluation
from sumo_rl_drive.builtin import resolve_agent, resolve_scenario
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import (
    LANE_CHOICE_BAND,
    PAPER_OBSERVATION,
    ActionFrame,
    ObservationSettings,
)
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.evaluation.in_training import DEFAULT_EVAL_SEED, HighwayEvaluator
from sumo_rl_drive.reward import load_reward
from sumo_rl_drive.scenario import Scenario
from sumo_rl_drive.scenario_set import ScenarioSet, as_set, load_scenario_or_set
from sumo_rl_drive.seeds import check_seed


@dataclass(frozen=True)
class HighwayEnvFactory:
    """Builds the highway env of one worker; picklable, so spawned workers can call it.

    It carries the validated :class:`Scenario` (or :class:`ScenarioSet`) itself, not its
    file: every worker, also a replacement started after the file was edited, trains on
    what ``config.yaml`` records.
    """

    scenario: Scenario | ScenarioSet
    reward: str | dict[str, Any] | None = None  # overrides the scenario's reward if set
    action_frame: ActionFrame = "vehicle"  # see sumo_rl_drive.env.settings
    lane_choice_band: float = LANE_CHOICE_BAND  # the agent file's
    observation: ObservationSettings = PAPER_OBSERVATION  # the agent file's
    guard_penalty: float | None = None  # train behind the cut-in guard if set (AgentConfig)

    def __call__(self, seed: int) -> gymnasium.Env[Any, Any]:
        """A new env; the worker's first ``reset(seed=seed)`` seeds it and starts SUMO."""
        sc = self.scenario
        if self.reward is not None:
            sc = sc.with_reward(self.reward)
        env = HighwayCruiseEnv(
            sc,
            action_frame=self.action_frame,
            observation=self.observation,
            lane_choice_band=self.lane_choice_band,
        )
        if self.guard_penalty is None:
            return env
        from sumo_rl_drive.policies.guard import GuardedTraining

        return GuardedTraining(env, self.guard_penalty)


@dataclass(frozen=True)
class EvalOptions:
    """``train --eval-*``: evaluate every ``every`` steps (0: never) on ``scenarios``
    (default: the training scenario; a set file stands for its members, each evaluated
    on its own), ``episodes`` each, seeds ``seed`` onward."""

    every: int = 200_000
    scenarios: tuple[str | Path, ...] = ()
    episodes: int = 5
    seed: int = DEFAULT_EVAL_SEED

    def periodic(
        self,
        training: Scenario | ScenarioSet,
        frame: ActionFrame,
        observation: ObservationSettings = PAPER_OBSERVATION,
        lane_choice_band: float = LANE_CHOICE_BAND,
    ) -> PeriodicEvaluation | None:
        """The trainer's evaluation settings, the scenario files loaded (ConfigError)."""
        if self.every < 0:
            raise ConfigError(f"--eval-every: {self.every} must be >= 0 (0: no evaluation)")
        if self.episodes < 1:
            raise ConfigError(f"--eval-episodes: {self.episodes} must be >= 1")
        check_seed(self.seed, "--eval-seed", last=self.seed + self.episodes - 1)
        if self.every == 0:
            return None
        loaded = [load_scenario_or_set(resolve_scenario(s)) for s in self.scenarios]
        scenarios = tuple(m for sc in (loaded or [training]) for m in as_set(sc).members)
        names = [m.name for m in scenarios]
        if len(set(names)) < len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise ConfigError(f"--eval-scenario: scenario names given twice: {twice}")
        evaluator = HighwayEvaluator(
            scenarios, self.episodes, self.seed, frame, observation, lane_choice_band
        )
        return PeriodicEvaluation(evaluator, self.every)


def _evaluation_record(periodic: PeriodicEvaluation | None) -> dict[str, Any] | None:
    """What ``config.yaml`` records of the periodic evaluation."""
    ev = periodic.evaluator if periodic is not None else None
    if periodic is None or not isinstance(ev, HighwayEvaluator):
        return None
    return {
        "every": periodic.every,
        "scenarios": [s.model_dump(mode="json") for s in ev.scenarios],
        "scenario_files": [str(s.source) for s in ev.scenarios],
        "episodes": ev.episodes,
        "seed": ev.seed,
    }


def run_training(
    scenario: str | Path,
    agent: str | Path,
    workers: int,
    steps: int,
    out: Path,
    seed: int,
    resume: bool,
    progress: bool,
    init_from: Path | None = None,
    evaluation: EvalOptions = EvalOptions(),
    tensorboard: bool = False,
    backend: BackendName = "mp",
    address: str | None = None,
) -> int:
    """Validate the options and files, then train; returns the exit code. ``scenario``
    and ``agent`` are files or shipped names (:mod:`sumo_rl_drive.builtin`)."""
    from sumo_rl_drive.a3c import run_folder
    from sumo_rl_drive.a3c.config import load_agent
    from sumo_rl_drive.a3c.train_config import check_workers
    from sumo_rl_drive.a3c.trainer import TrainConfig, summary_line, train

    check_seed(seed, "--seed")
    if workers < 1:
        raise ConfigError(f"--workers: {workers} must be >= 1")
    if backend == "mp":
        check_workers(workers, "--workers")  # this machine's cores; a cluster has its own
    if address is not None and backend != "ray":
        raise ConfigError("--address: only with --backend ray")
    if steps < 1:
        raise ConfigError(f"--steps: {steps} must be >= 1")
    scenario, agent = resolve_scenario(scenario), resolve_agent(agent)
    sc = load_scenario_or_set(scenario)
    agent_cfg = load_agent(agent)
    periodic = evaluation.periodic(
        sc, agent_cfg.action_frame, agent_cfg.observation, agent_cfg.lane_choice_band
    )
    run_folder.check_run_folder(out, resume, "--out")  # creates nothing
    if backend == "ray":  # a missing extra or a bad address: before anything is written
        from sumo_rl_drive.a3c.ray_backend import connect

        connect(address, workers)
    resolved = {
        "scenario_file": str(Path(scenario).resolve()),
        "scenario": sc.model_dump(mode="json"),
        "reward": sc.reward_spec().to_dict(),
        "training_reward": (
            load_reward(agent_cfg.training_reward, source="training_reward").to_dict()
            if agent_cfg.training_reward is not None
            else None
        ),
        "agent_file": str(Path(agent).resolve()),
        "evaluation": _evaluation_record(periodic),
    }
    summary = train(
        TrainConfig(
            env_factory=HighwayEnvFactory(
                sc,
                reward=agent_cfg.training_reward,
                action_frame=agent_cfg.action_frame,
                lane_choice_band=agent_cfg.lane_choice_band,
                observation=agent_cfg.observation,
                guard_penalty=agent_cfg.training_guard_penalty,
            ),
            agent=agent_cfg,
            out_dir=out,
            steps=steps,
            workers=workers,
            seed=seed,
            resume=resume,
            init_from=init_from,
            resolved_config=resolved,
            progress=progress,
            evaluation=periodic,
            tensorboard=tensorboard,
            backend=backend,
            ray_address=address,
        )
    )
    if not progress:  # else the trainer printed it below the bar
        print(summary_line(summary))
    return 0
