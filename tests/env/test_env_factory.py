"""The workers' env factory applies the agent file's training reward and action frame."""

from __future__ import annotations

import pickle

from helpers import ROOT

from sumo_rl_drive.reward import load_reward
from sumo_rl_drive.scenario import load_scenario
from sumo_rl_drive.training import HighwayEnvFactory

SCENARIO = load_scenario(ROOT / "routes" / "highway.yaml")


def test_defaults_are_the_scenarios_reward_and_the_vehicle_frame() -> None:
    env = HighwayEnvFactory(SCENARIO)(seed=0)  # SUMO starts only on the first reset
    assert env.action_frame == "vehicle"
    assert env.reward_spec.to_dict() == load_reward("highway-paper").to_dict()


def test_overrides_survive_pickling_for_spawned_workers() -> None:
    factory = pickle.loads(pickle.dumps(HighwayEnvFactory(SCENARIO, "highway-edge-margin", "road")))
    env = factory(seed=0)
    assert env.action_frame == "road"
    assert env.reward_spec.to_dict() == load_reward("highway-edge-margin").to_dict()


def test_a_guard_penalty_puts_the_env_behind_the_cut_in_guard() -> None:
    from sumo_rl_drive.policies.guard import GuardedTraining

    factory = pickle.loads(
        pickle.dumps(HighwayEnvFactory(SCENARIO, None, "road", guard_penalty=0.5))
    )
    env = factory(seed=0)
    assert isinstance(env, GuardedTraining) and env.penalty == 0.5
    assert env.highway.action_frame == "road"


def test_the_factory_carries_the_scenario_not_its_file(tmp_path) -> None:
    """A replacement worker built after the file was edited drives what was validated."""
    import shutil

    scenario_file = tmp_path / "highway.yaml"
    shutil.copy(ROOT / "routes" / "highway.yaml", scenario_file)
    text = scenario_file.read_text().replace("../networks/", f"{ROOT / 'networks'}/")
    scenario_file.write_text(text)
    factory = pickle.loads(pickle.dumps(HighwayEnvFactory(load_scenario(scenario_file))))
    scenario_file.write_text(text.replace("speed_kmh: 90", "speed_kmh: 60"))
    env = factory(seed=0)
    assert env.scenario.traffic.traveling.speed_kmh == 90
