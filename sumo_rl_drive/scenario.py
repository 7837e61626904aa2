"""Scenario files: one YAML file per traffic setting, validated when loaded.

A scenario names the network and driving side, the traffic of each lane, the ego's
start, action scales and vehicle, the episode and step length, the reward and the seed.
Every field maps one to one onto the frozen models below; an unknown key, a wrong type,
an out-of-range value or a missing network is a :class:`ConfigError` whose one-line
message names the file, the field and what is allowed.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from sumo_rl_drive.config_files import (
    allowed_keys,
    describe_validation_error,
    read_yaml_mapping,
    reject_bool_numbers,
)
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.reward import RewardSpec, load_reward
from sumo_rl_drive.seeds import MAX_SEED
from sumo_rl_drive.sim.cars import CAR_LENGTH_M, CAR_MIN_GAP_M, CAR_TAU_S
from sumo_rl_drive.sim.network import DrivingSide, is_lefthand, read_net_header
from sumo_rl_drive.sim.road import road_geometry
from sumo_rl_drive.units import KMH_PER_MS
from sumo_rl_drive.vehicle.model import VehicleParams

Range = tuple[float, float]
#: A scenario's (or set's) name: up to 64 letters, digits, spaces and . + - _.
NAME_PATTERN = r"^[\w+-][\w .+-]{0,63}$"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    _no_bool_numbers = field_validator("*", mode="before")(classmethod(reject_bool_numbers))


class NetworkConfig(_Model):
    """Which built ring network to drive on."""

    file: Path = Field(description="the .net.xml, relative to the scenario file")
    driving_side: DrivingSide = Field("left", description="'left' (paper, Japan) or 'right'")


class LaneTraffic(_Model):
    """Background traffic of one lane: every car cruises at the lane's speed."""

    speed_kmh: float | Range = Field(
        description="cruising speed [km/h], or [low, high] drawn uniformly per episode"
    )
    density_per_km: float | Range = Field(
        description="cars per km of lane, or [low, high] drawn uniformly per episode"
    )

    @field_validator("speed_kmh")
    @classmethod
    def _lane_speed(cls, v: float | Range) -> float | Range:
        lo, hi = (v, v) if isinstance(v, (int, float)) else v
        if lo <= 0 or hi > 200 or hi < lo:
            got = list(v) if isinstance(v, tuple) else v
            raise ValueError(
                f"must be within (0, 200] km/h, or a range [low, high] with low <= high, got {got}"
            )
        return v

    @field_validator("density_per_km")
    @classmethod
    def _density(cls, v: float | Range) -> float | Range:
        lo, hi = (v, v) if isinstance(v, (int, float)) else v
        if lo < 0 or hi < lo:
            got = list(v) if isinstance(v, tuple) else v
            raise ValueError(f"must be >= 0, or a range [low, high] with low <= high, got {got}")
        return v

    @model_validator(mode="after")
    def _fits(self) -> LaneTraffic:
        hi = self.density_range[1]
        if hi > self.max_density_per_km:
            raise ValueError(
                f"density_per_km {hi:g} is more cars than fit at {self.speed_range[1]:g} km/h: "
                f"allowed up to {self.max_density_per_km:.1f} "
                f"(car + min gap + {CAR_TAU_S:g} s headway)"
            )
        return self

    @property
    def density_range(self) -> Range:
        """(low, high) density [cars/km]."""
        d = self.density_per_km
        return (float(d), float(d)) if isinstance(d, (int, float)) else (float(d[0]), float(d[1]))

    @property
    def speed_range(self) -> Range:
        """(low, high) cruising speed [km/h]."""
        v = self.speed_kmh
        return (float(v), float(v)) if isinstance(v, (int, float)) else (float(v[0]), float(v[1]))

    @property
    def max_density_per_km(self) -> float:
        """Densest spacing at which SUMO can insert every car at the lane's highest speed
        [cars/km]."""
        top = self.speed_range[1] / KMH_PER_MS
        return 1000.0 / (CAR_LENGTH_M + CAR_MIN_GAP_M + CAR_TAU_S * top)


class TrafficConfig(_Model):
    """Per-lane background traffic."""

    traveling: LaneTraffic = Field(description="lane 0, the slow lane")
    passing: LaneTraffic = Field(description="lane 1, the fast lane")


class EgoStart(_Model):
    """Where the ego starts: a value, or 'random' (drawn from the episode's RNG)."""

    lane: Literal["traveling", "passing", "random"] = "traveling"
    position_m: float | Literal["random"] = Field(
        "random", description="ring coordinate of the start [m], or 'random'"
    )
    speed_kmh: float | Range | Literal["random"] = Field(
        100.0, description="start speed [km/h], [low, high], or 'random' (60-120)"
    )

    @field_validator("speed_kmh")
    @classmethod
    def _speed(cls, v: Any) -> Any:
        vals = [v] if isinstance(v, (int, float)) else (v if isinstance(v, tuple) else [])
        if any(x < 0 or x > 200 for x in vals):
            raise ValueError(f"must be within [0, 200] km/h (got {v!r})")
        if isinstance(v, tuple) and v[0] > v[1]:
            raise ValueError(f"a range must be [low, high] with low <= high (got {list(v)})")
        return v

    @field_validator("position_m")
    @classmethod
    def _position(cls, v: Any) -> Any:
        if isinstance(v, (int, float)) and v < 0:
            raise ValueError(f"must be >= 0 m (ring coordinate) or 'random' (got {v})")
        return v


class ActionScale(_Model):
    """Acceleration that an action of 1.0 means [m/s²]."""

    accel_x: float = Field(3.0, gt=0, le=50, description="longitudinal scale [m/s²]")
    accel_y: float = Field(6.0, gt=0, le=50, description="lateral scale [m/s²]")


class EgoConfig(_Model):
    """The co-simulated ego car."""

    start: EgoStart = EgoStart()
    action_scale: ActionScale = ActionScale()
    vehicle: dict[str, float] = Field(
        default_factory=dict, description="overrides of VehicleParams fields"
    )

    @field_validator("vehicle")
    @classmethod
    def _vehicle(cls, v: dict[str, float]) -> dict[str, float]:
        allowed = set(VehicleParams.__dataclass_fields__)
        unknown = set(v) - allowed
        if unknown:
            raise ValueError(f"unknown {sorted(unknown)}; allowed: {sorted(allowed)}")
        VehicleParams(**v)  # raises ConfigError naming the field
        return v

    def vehicle_params(self) -> VehicleParams:
        """The ego's vehicle parameters."""
        return VehicleParams(**self.vehicle)


class EpisodeConfig(_Model):
    """Episode timing."""

    length_s: float = Field(200.0, gt=0, le=1e6, description="truncation after this [s]")
    step_length_s: float = Field(
        0.1, ge=0.001, le=1.0, description="simulation step [s], a multiple of SUMO's 1 ms"
    )

    @field_validator("step_length_s")
    @classmethod
    def _whole_ms(cls, v: float) -> float:
        if abs(v * 1000 - round(v * 1000)) > 1e-6:
            raise ValueError(f"must be a whole number of milliseconds (SUMO's resolution), got {v}")
        return v

    @model_validator(mode="after")
    def _one_step_at_least(self) -> EpisodeConfig:
        if self.length_s < self.step_length_s:
            raise ValueError(
                f"length_s {self.length_s} is shorter than one step ({self.step_length_s} s)"
            )
        return self

    @property
    def max_steps(self) -> int:
        """Steps before truncation."""
        return int(round(self.length_s / self.step_length_s))


class Scenario(_Model):
    """A whole scenario file."""

    name: str = Field(
        pattern=NAME_PATTERN,
        description="short name, used in reports and file names: up to 64 letters, digits, "
        "spaces and . + - _, not starting with a space or a dot",
    )
    network: NetworkConfig
    traffic: TrafficConfig
    ego: EgoConfig = EgoConfig()
    episode: EpisodeConfig = EpisodeConfig()
    reward: str | dict[str, Any] = Field("highway-paper", description="preset name or inline spec")
    seed: int = Field(
        0,
        ge=0,
        le=MAX_SEED,
        description="default seed: a new env's first reset() without a seed is "
        "reset(seed=seed), later unseeded resets continue the RNG; also scenario build's",
    )
    circuit: bool = Field(
        False,
        description="a circuit course (routes/circuits/, the paper's first experiment): "
        "evaluation reports laps and lap times; no background traffic (densities 0)",
    )
    source: Path | None = Field(None, exclude=True, description="file it was loaded from")

    @model_validator(mode="after")
    def _circuit_has_no_traffic(self) -> Scenario:
        lanes = (self.traffic.traveling, self.traffic.passing)
        if self.circuit and any(lane.density_range[1] > 0 for lane in lanes):
            raise ValueError("circuit: true takes no background traffic (density_per_km: 0)")
        return self

    @property
    def network_path(self) -> Path:
        """Absolute path of the network file."""
        base = self.source.parent if self.source else Path.cwd()
        return (base / self.network.file).resolve()

    def reward_spec(self) -> RewardSpec:
        """The loaded reward spec."""
        return load_reward(self.reward, source=f"{self.source or self.name}: reward")

    def with_reward(self, reward: str | dict[str, Any]) -> Scenario:
        """The same scenario scored with ``reward`` (a preset name or an inline spec)."""
        return self.model_copy(update={"reward": reward})

    def with_length(self, length_s: float) -> Scenario:
        """The same scenario with episodes ``length_s`` long (not validated: check first)."""
        episode = self.episode.model_copy(update={"length_s": length_s})
        return self.model_copy(update={"episode": episode})

    def with_random_start(self) -> Scenario:
        """The same scenario with the ego starting anywhere on the ring (``position_m:
        random``), in the same lane and at the same speed."""
        start = self.ego.start.model_copy(update={"position_m": "random"})
        ego = self.ego.model_copy(update={"start": start})
        return self.model_copy(update={"ego": ego})


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file; :class:`ConfigError` on any problem."""
    path = Path(path)
    raw = read_yaml_mapping(path, "scenario")
    if "members" in raw:
        raise ConfigError(
            f"{path}: a scenario set (it has members); this takes one scenario file, "
            "e.g. one of its members"
        )
    return scenario_from_dict(raw, source=path)


def scenario_from_dict(raw: dict[str, Any], source: Path | None = None) -> Scenario:
    """Validate a scenario given as a dict (as parsed from YAML)."""
    where = str(source) if source else "scenario"
    if "source" in raw:  # set by the loader, not a scenario field
        allowed = ", ".join(allowed_keys(Scenario, ()))
        raise ConfigError(f"{where}: source: unknown field; allowed: {allowed}")
    try:
        sc = Scenario.model_validate({**raw, "source": source})
    except ValidationError as e:
        raise ConfigError(
            f"{where}: {describe_validation_error(e, Scenario, _UNION_ALLOWED)}"
        ) from None
    if not sc.network_path.is_file():
        raise ConfigError(
            f"{where}: network.file: {sc.network_path} does not exist "
            f"(build it with `sumo-rl-drive network build`)"
        )
    sc.reward_spec()  # reward errors at load time
    _check_side(sc, where)
    _check_ring(sc, where)
    return sc


def _check_ring(sc: Scenario, where: str) -> None:
    """The network is a ring the env can drive, and a fixed start lies on it."""
    try:
        length = road_geometry(sc.network_path).length
    except ConfigError as exc:  # names the file: not a readable network, not a closed ring
        raise ConfigError(f"{where}: network.file: {exc}") from None
    position = sc.ego.start.position_m
    if isinstance(position, float | int) and position >= length:
        raise ConfigError(
            f"{where}: ego.start.position_m: {position:g} m is beyond the ring, which is "
            f"{length:.1f} m long (allowed: [0, {length:.1f}) or 'random')"
        )


def _check_side(sc: Scenario, where: str) -> None:
    head = read_net_header(sc.network_path)
    if not re.search(r"<net[\s>]", head):
        raise ConfigError(
            f"{where}: network.file: {sc.network.file} is not a SUMO network (no <net> element); "
            f"build one with `sumo-rl-drive network build`"
        )
    lefthand = is_lefthand(head)
    if lefthand != (sc.network.driving_side == "left"):
        built = "left" if lefthand else "right"
        raise ConfigError(
            f"{where}: network.driving_side: {sc.network.driving_side!r} but "
            f"{sc.network.file} is built for {built!r}-hand traffic"
        )


#: What the fields with several accepted forms (pydantic unions) allow, for messages.
_UNION_ALLOWED = {
    "density_per_km": "a number >= 0 [cars/km] or a [low, high] pair",
    "speed_kmh": "a number in [0, 200] [km/h] or a [low, high] pair ('random' too for the "
    "ego's start)",
    "position_m": "a number >= 0 [m] (ring coordinate) or 'random'",
    "reward": "a preset name or an inline spec mapping {name, gamma, terms}",
}


def draw_density(lane: LaneTraffic, rng: Any) -> float:
    """One episode's density [cars/km] from the lane's range."""
    return _draw(lane.density_range, rng)


def draw_speed(lane: LaneTraffic, rng: Any) -> float:
    """One episode's cruising speed [km/h] from the lane's range (a fixed speed draws
    nothing from ``rng``, so files without ranges replay as before)."""
    return _draw(lane.speed_range, rng)


def _draw(bounds: Range, rng: Any) -> float:
    lo, hi = bounds
    return lo if math.isclose(lo, hi) else float(rng.uniform(lo, hi))
