"""HighwayCruise-v0's contract beyond one step: no step after an episode ends, copies
(pickle, deepcopy) of the env and of its reward, and the scenario's seed as a new env's
default seed.

libsumo runs one simulation per process: every SUMO test closes its envs.
"""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium
import numpy as np
import pytest
from helpers import ROOT

from sumo_rl_drive import ENV_ID
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.policies.guard import GuardedTraining
from sumo_rl_drive.reward.presets import PRESETS
from sumo_rl_drive.reward.spec import RewardSpec, load_reward
from sumo_rl_drive.scenario import Scenario, scenario_from_dict

ZERO = np.zeros(2, np.float32)
LEFT = np.array([0.0, 1.0], np.float32)  # full lateral action: off the road within ~3 s


@pytest.fixture
def scenario(highway_dict: dict[str, Any]) -> Any:
    """``scenario(seed=0, length_s=200, empty=False)``: ``routes/highway.yaml`` with the
    ego starting 60 m into the south straight, optionally without traffic."""

    def _scenario(seed: int = 0, length_s: float = 200.0, empty: bool = False) -> Scenario:
        raw = copy.deepcopy(highway_dict)
        raw["seed"] = seed
        raw["episode"]["length_s"] = length_s
        raw["ego"]["start"]["position_m"] = 60.0
        if empty:
            for lane in ("traveling", "passing"):
                raw["traffic"][lane]["density_per_km"] = 0
        return scenario_from_dict(raw, source=ROOT / "routes" / "test-contract.yaml")

    return _scenario


@pytest.fixture
def envs():
    """``envs(env)`` registers an env to be closed after the test (in this order)."""
    made: list[gymnasium.Env[Any, Any]] = []

    def _keep(env: Any) -> Any:
        made.append(env)
        return env

    yield _keep
    for env in made:
        env.close()


def drive_until_the_end(env: gymnasium.Env[Any, Any], action: np.ndarray, limit: int) -> tuple:
    """Step with ``action`` until the episode ends; the last step's result."""
    for _ in range(limit):
        result = env.step(action)
        if result[2] or result[3]:
            return result
    raise AssertionError(f"the episode did not end within {limit} steps")


# ---------------------------------------------------------------------------- episode ends


@pytest.mark.sumo
def test_a_step_after_termination_raises_until_reset(scenario, envs):
    env = envs(gymnasium.make(ENV_ID, scenario=scenario(empty=True)))
    env.reset(seed=3)
    _, _, terminated, truncated, info = drive_until_the_end(env, LEFT, 60)
    assert terminated and not truncated and info["offroad"]
    steps = env.unwrapped.episode_steps
    for _ in range(2):  # no reward after the end, however often asked
        with pytest.raises(RuntimeError, match=r"ended.*call reset\(\)"):
            env.step(ZERO)
    assert env.unwrapped.episode_steps == steps
    obs, info = env.reset()  # unseeded: clears it as well
    assert info["sim_time_s"] == 0.0
    _, _, terminated, truncated, _ = env.step(ZERO)
    assert not (terminated or truncated)


@pytest.mark.sumo
def test_a_step_after_truncation_raises_until_reset(scenario, envs):
    env = envs(HighwayCruiseEnv(scenario(length_s=0.5, empty=True)))
    assert env.max_steps == 5
    env.reset(seed=0)
    for k in range(1, 6):
        _, _, terminated, truncated, _ = env.step(ZERO)
        assert not terminated and truncated is (k == 5)
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        env.step(ZERO)
    env.reset(seed=0)
    assert env.step(ZERO)[3] is False


@pytest.mark.sumo
def test_the_guarded_training_env_raises_after_the_end_too(scenario, envs):
    env = envs(GuardedTraining(HighwayCruiseEnv(scenario(length_s=0.3, empty=True)), 1.0))
    env.reset(seed=0)
    assert drive_until_the_end(env, ZERO, 3)[3] is True
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        env.step(ZERO)
    env.reset()
    assert env.step(ZERO)[3] is False


# ---------------------------------------------------------------------------- copies


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_a_reward_spec_survives_pickle_and_deepcopy(preset: str) -> None:
    spec = load_reward(preset)
    for twin in (pickle.loads(pickle.dumps(spec)), copy.deepcopy(spec), copy.copy(spec)):
        assert isinstance(twin, RewardSpec)
        assert twin == spec and twin.to_dict() == spec.to_dict()
        assert twin.labels == spec.labels
        for mine, theirs in zip(spec.terms, twin.terms, strict=True):
            assert dict(mine.params) == dict(theirs.params)
            for f in (-1.0, 0.0, 0.3, 25.0):  # the rebuilt evaluation functions agree
                assert mine.bind()(f) == theirs.bind()(f)


def test_a_reward_term_with_a_sequence_parameter_stays_read_only_after_a_copy() -> None:
    term = next(t for t in load_reward("highway-paper").terms if t.function == "two_targets")
    twin = copy.deepcopy(term)
    assert twin == term and isinstance(twin.params["alphas"], tuple)
    with pytest.raises(TypeError):
        twin.params["alphas"] = (1.0,)  # type: ignore[index]


def test_a_fresh_env_pickles_and_deep_copies(scenario) -> None:
    env = HighwayCruiseEnv(scenario(), action_frame="road")
    for twin in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert isinstance(twin, HighwayCruiseEnv) and twin is not env
        assert twin.scenario == env.scenario
        assert twin.reward_spec.to_dict() == env.reward_spec.to_dict()
        assert twin.action_frame == "road" and not twin.bridge.running
        assert twin.bridge is not env.bridge and twin.bridge.scenario == env.scenario
    made = gymnasium.make(ENV_ID, scenario=scenario())  # behind gymnasium's wrappers
    twin = copy.deepcopy(made)
    assert isinstance(twin.unwrapped, HighwayCruiseEnv) and twin.unwrapped is not made.unwrapped
    assert isinstance(pickle.loads(pickle.dumps(made)).unwrapped, HighwayCruiseEnv)


@pytest.mark.sumo
def test_a_copy_of_a_fresh_env_runs_its_own_episode(scenario, envs):
    env = envs(HighwayCruiseEnv(scenario()))
    twin = envs(copy.deepcopy(env))
    thawed = envs(pickle.loads(pickle.dumps(env)))
    runs = []
    for e in (twin, thawed, env):  # each reset takes SUMO over from the one before
        obs, info = e.reset(seed=4)
        runs.append((obs, info, [e.step(ZERO)[:2] for _ in range(5)]))
    for obs, info, steps in runs[:2]:
        np.testing.assert_array_equal(obs, runs[2][0])
        assert info == runs[2][1]
        for (o, r), (o2, r2) in zip(steps, runs[2][2], strict=True):
            np.testing.assert_array_equal(o, o2)
            assert r == r2


@pytest.mark.sumo
def test_a_running_env_refuses_to_be_copied_and_copies_again_once_closed(scenario, envs):
    env = envs(gymnasium.make(ENV_ID, scenario=scenario()))
    env.reset(seed=1)
    env.step(ZERO)
    for copier in (copy.deepcopy, pickle.dumps):
        with pytest.raises(TypeError, match="SUMO simulation runs.*cannot be copied"):
            copier(env)
    env.step(ZERO)  # the refused copy left the env as it was
    env.close()
    twin = envs(copy.deepcopy(env))
    obs, info = twin.reset(seed=1)
    assert info["sim_time_s"] == 0.0 and twin.observation_space.contains(obs)


# ---------------------------------------------------------------------------- default seed


def first_episode(env: gymnasium.Env[Any, Any], seed: int | None) -> list[Any]:
    """The reset's observation and info, 5 steps, and the next reset's observation."""
    obs, info = env.reset(seed=seed)
    out: list[Any] = [obs.tolist(), info]
    out += [(o.tolist(), r) for o, r, *_ in (env.step(ZERO) for _ in range(5))]
    out.append(env.reset()[0].tolist())  # unseeded: continues the RNG
    env.close()
    return out


@pytest.mark.sumo
def test_a_new_env_reset_without_a_seed_uses_the_scenarios_seed(scenario, envs):
    sc = scenario(seed=7)
    unseeded = [first_episode(envs(gymnasium.make(ENV_ID, scenario=sc)), None) for _ in "ab"]
    assert unseeded[0] == unseeded[1]  # reproducible
    seeded = first_episode(envs(gymnasium.make(ENV_ID, scenario=sc)), 7)
    assert unseeded[0] == seeded  # as reset(seed=7), also the unseeded reset after it
    env = envs(HighwayCruiseEnv(sc))
    env.reset()
    assert env.np_random_seed == 7
    other = first_episode(envs(gymnasium.make(ENV_ID, scenario=scenario(seed=8))), None)
    assert other[0] != unseeded[0]  # another scenario seed: another first episode


@pytest.mark.sumo
def test_the_scenarios_seed_does_not_change_seeded_resets(scenario, envs):
    """Callers that pass a seed (training, evaluation, distillation) see the same episodes
    whatever the scenario's seed."""
    runs = [
        first_episode(envs(gymnasium.make(ENV_ID, scenario=scenario(seed=s))), 5) for s in (0, 9)
    ]
    assert runs[0] == runs[1]


@pytest.mark.sumo
def test_later_unseeded_resets_continue_the_rng(scenario, envs):
    env = envs(gymnasium.make(ENV_ID, scenario=scenario()))
    first, _ = env.reset()
    second, _ = env.reset()
    assert first.tolist() != second.tolist()  # not the scenario's seed again
