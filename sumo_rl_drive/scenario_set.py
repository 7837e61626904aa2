"""Scenario sets: several scenario files, one drawn per episode (a training distribution).

A set file names member scenario files and their weights; each episode the env draws a
member (probability proportional to its weight) and drives it: its network, driving side,
traffic (lane speeds and densities, ranges drawn per episode as in any scenario), ego
start and episode length. What a policy's actions and returns mean must not change from
one episode to the next, so the members agree on the reward, the step length, the action
scales and the ego's vehicle (checked when the set is loaded)::

    name: generalist-train
    members:                        # paths relative to this file
      - {file: generalist/slow-r150-left.yaml, weight: 2}
      - generalist/fast-r250-right.yaml     # weight 1
    seed: 0

Every tool that takes a scenario file takes a set file too where a distribution makes
sense (``train``, ``train --eval-scenario``, ``scenario check``); a plain scenario is a
set of one (:func:`as_set`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sumo_rl_drive.config_files import describe_validation_error, read_yaml_mapping
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.reward import RewardSpec
from sumo_rl_drive.scenario import NAME_PATTERN, Scenario, load_scenario
from sumo_rl_drive.seeds import MAX_SEED

MAX_MEMBERS = 256

#: What the members of a set must share: field name -> how to read it off a member.
SHARED_FIELDS = {
    "reward": lambda sc: sc.reward_spec().to_dict(),
    "episode.step_length_s": lambda sc: sc.episode.step_length_s,
    "ego.action_scale": lambda sc: sc.ego.action_scale,
    "ego.vehicle": lambda sc: sc.ego.vehicle,
}


class _MemberEntry(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    file: Path = Field(description="a scenario file, relative to the set file")
    weight: float = Field(1.0, gt=0, le=1e6, description="relative draw probability")


class _SetFile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str = Field(pattern=NAME_PATTERN, description="short name, as a scenario's")
    members: list[_MemberEntry | Path] = Field(
        min_length=1, max_length=MAX_MEMBERS, description="scenario files, or {file, weight}"
    )
    seed: int = Field(0, ge=0, le=MAX_SEED, description="default seed, as a scenario's")


class ScenarioSet(BaseModel):
    """A validated set: its member scenarios and their draw weights."""

    model_config = ConfigDict(frozen=True)

    name: str
    members: tuple[Scenario, ...]
    weights: tuple[float, ...]
    seed: int = 0
    source: Path | None = Field(None, exclude=True)

    @property
    def probabilities(self) -> np.ndarray:
        """Each member's draw probability."""
        w = np.asarray(self.weights, dtype=float)
        return w / w.sum()

    def draw(self, rng: np.random.Generator) -> Scenario:
        """One episode's member; a set of one draws nothing from ``rng``."""
        if len(self.members) == 1:
            return self.members[0]
        return self.members[int(rng.choice(len(self.members), p=self.probabilities))]

    def reward_spec(self) -> RewardSpec:
        """The members' reward (they share it)."""
        return self.members[0].reward_spec()

    def with_reward(self, reward: str | dict[str, Any]) -> ScenarioSet:
        """The same set with ``reward`` in every member."""
        members = tuple(m.model_copy(update={"reward": reward}) for m in self.members)
        return self.model_copy(update={"members": members})

    def with_length(self, length_s: float) -> ScenarioSet:
        """The same set with every member's episodes ``length_s`` long."""
        members = tuple(m.with_length(length_s) for m in self.members)
        return self.model_copy(update={"members": members})

    def describe(self) -> list[str]:
        """One line per member: weight share and what it draws."""
        return [
            f"{p:6.1%}  {describe_scenario(m)}"
            for m, p in zip(self.members, self.probabilities, strict=True)
        ]


def as_set(scenario: Scenario | ScenarioSet) -> ScenarioSet:
    """``scenario`` itself if a set, else the set of that one scenario."""
    if isinstance(scenario, ScenarioSet):
        return scenario
    return ScenarioSet(
        name=scenario.name,
        members=(scenario,),
        weights=(1.0,),
        seed=scenario.seed,
        source=scenario.source,
    )


def is_set_file(raw: dict[str, Any]) -> bool:
    """Whether a parsed file is a set file (it has ``members``) rather than a scenario."""
    return "members" in raw


def load_scenario_or_set(path: str | Path) -> Scenario | ScenarioSet:
    """A scenario file as :class:`Scenario`, a set file as :class:`ScenarioSet`
    (:class:`ConfigError` on any problem, naming the file and the field)."""
    path = Path(path)
    raw = read_yaml_mapping(path, "scenario")
    if not is_set_file(raw):
        return load_scenario(path)
    try:
        spec = _SetFile.model_validate(raw)
    except ValidationError as e:
        detail = describe_validation_error(e, _SetFile, {"members": "a path or {file, weight}"})
        raise ConfigError(f"{path}: {detail}") from None
    members, weights = [], []
    for i, entry in enumerate(spec.members):
        file, weight = (entry, 1.0) if isinstance(entry, Path) else (entry.file, entry.weight)
        member_path = path.parent / file
        try:
            member = read_yaml_mapping(member_path, "scenario")
        except ConfigError as exc:
            raise ConfigError(f"{path}: members[{i}]: {exc}") from None
        if is_set_file(member):
            raise ConfigError(f"{path}: members[{i}]: {file} is a set file (sets do not nest)")
        members.append(load_scenario(member_path))
        weights.append(weight)
    names = [m.name for m in members]
    if len(set(names)) < len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ConfigError(f"{path}: members: scenario names must differ (given twice: {twice})")
    _check_shared(path, members)
    return ScenarioSet(
        name=spec.name, members=tuple(members), weights=tuple(weights), seed=spec.seed, source=path
    )


def _check_shared(path: Path, members: list[Scenario]) -> None:
    first = members[0]
    for field, read in SHARED_FIELDS.items():
        for m in members[1:]:
            if read(m) != read(first):
                raise ConfigError(
                    f"{path}: members: {m.source} and {first.source} differ in {field}; the "
                    "members of a set must share the reward, step length, action scales and "
                    "ego vehicle"
                )


def describe_scenario(sc: Scenario) -> str:
    """One line: network, driving side and what the traffic draws."""
    t = sc.traffic

    def span(lo: float, hi: float) -> str:
        return f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"

    return (
        f"{sc.name}: {sc.network.driving_side}-hand on {sc.network.file.name}, traveling "
        f"{span(*t.traveling.speed_range)} km/h × {span(*t.traveling.density_range)} /km, "
        f"passing {span(*t.passing.speed_range)} km/h × {span(*t.passing.density_range)} /km, "
        f"{sc.episode.length_s:g} s episodes"
    )
