"""The evaluation that ``train --eval-every`` runs: the current weights on fixed seeds.

:class:`HighwayEvaluator` is the :data:`~sumo_rl_drive.a3c.periodic_eval.Evaluator` of
the highway env: for each scenario, ``episodes`` episodes with seeds ``seed ...
seed + episodes - 1``, the policy's mean action (deterministic), the scenario's own
reward. It runs in the trainer's evaluation process, which keeps its env (its SUMO) from
one evaluation to the next while the scenario stays the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from sumo_rl_drive.a3c.checkpoint import PolicyActor
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.a3c.periodic_eval import EvalResult
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import (
    LANE_CHOICE_BAND,
    PAPER_OBSERVATION,
    ActionFrame,
    ObservationSettings,
)
from sumo_rl_drive.scenario import Scenario

DEFAULT_EVAL_SEED = 1_000_000  # far from the evaluation table's 1000-1009 and distil's 3000+


@dataclass(frozen=True)
class HighwayEvaluator:
    """Picklable: the validated scenarios travel with it to the evaluation process."""

    scenarios: tuple[Scenario, ...]
    episodes: int
    seed: int
    action_frame: ActionFrame
    observation: ObservationSettings = PAPER_OBSERVATION  # the policy's (AgentConfig)
    lane_choice_band: float = LANE_CHOICE_BAND  # the policy's (AgentConfig)

    def __call__(
        self, actor_state: dict[str, torch.Tensor], agent: AgentConfig, obs_size: int, act: int
    ) -> list[EvalResult]:
        torch.set_num_threads(1)
        actor, _ = build_models(obs_size, act, agent)
        actor.load_state_dict(actor_state)
        policy = PolicyActor(actor)
        return [self._scenario(policy, sc) for sc in self.scenarios]

    def _scenario(self, policy: PolicyActor, scenario: Scenario) -> EvalResult:
        env = _env(scenario, self.action_frame, self.observation, self.lane_choice_band)
        returns, speeds, sim_time, ends = [], [], 0.0, {"collision": 0, "offroad": 0}
        for k in range(self.episodes):
            obs, _ = env.reset(seed=self.seed + k)
            ret, speed_sum, steps = 0.0, 0.0, 0
            info: dict[str, Any] = {}
            done = False
            while not done:
                obs, reward, terminated, truncated, info = env.step(policy.act(obs))
                ret, speed_sum, steps = ret + reward, speed_sum + info["speed_kmh"], steps + 1
                done = terminated or truncated
            returns.append(ret)
            speeds.append(speed_sum / steps)
            sim_time += float(info["sim_time_s"])
            for end in ends:
                ends[end] += bool(info[end])
        return EvalResult(
            scenario=scenario.name,
            episodes=self.episodes,
            mean_return=sum(returns) / len(returns),
            collisions=ends["collision"],
            offroad=ends["offroad"],
            collisions_per_1000s=1000.0 * ends["collision"] / sim_time if sim_time else 0.0,
            mean_speed_kmh=sum(speeds) / len(speeds),
        )


_cached: dict[str, Any] = {}  # this process's env: {"key": ..., "env": ...}


def _env(
    scenario: Scenario, frame: ActionFrame, observation: ObservationSettings, band: float
) -> HighwayCruiseEnv:
    """The process's env for ``scenario`` (libsumo runs one simulation per process, so a
    different scenario closes the previous env first)."""
    key = (scenario.model_dump_json(), str(scenario.network_path), frame, observation, band)
    if _cached.get("key") != key:
        if "env" in _cached:
            _cached.pop("env").close()
        fresh = HighwayCruiseEnv(
            scenario, action_frame=frame, observation=observation, lane_choice_band=band
        )
        _cached["env"], _cached["key"] = fresh, key
    env: HighwayCruiseEnv = _cached["env"]
    return env
