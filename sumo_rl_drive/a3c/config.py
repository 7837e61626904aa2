"""Agent hyperparameters of the A3C learner (paper Appendix, Table 2) and their YAML loader."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from sumo_rl_drive.config_files import (
    describe_validation_error,
    read_yaml_mapping,
    reject_bool_numbers,
)
from sumo_rl_drive.env.observation import ray_fan
from sumo_rl_drive.env.preview import preview_edges
from sumo_rl_drive.env.settings import LANE_CHOICE_BAND, ActionFrame, ObservationSettings
from sumo_rl_drive.errors import ConfigError

MAX_HIDDEN_UNITS = 4096  # per layer: 4096 x 4096 float32 weights are 64 MiB a copy
MAX_HIDDEN_LAYERS = 8


class AgentConfig(BaseModel):
    """A3C hyperparameters; the defaults are the paper's (Table 2) where it gives them.

    Loss form (per rollout of T <= t_max steps, summed over the steps, not averaged):
    actor ``-sum_t log pi(a_t|s_t) A_t - entropy_beta * sum_t H(pi(.|s_t))``, critic
    ``value_loss_coef * sum_t (R_t - V(s_t))^2``. Actor and critic are separate networks
    with separate optimizers, so ``value_loss_coef`` only scales the critic's gradient;
    at 0.5 that gradient is exactly ``(V - R) dV/dtheta_v``, the paper's update.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    _no_bool_numbers = field_validator("*", mode="before")(classmethod(reject_bool_numbers))

    hidden_sizes: tuple[Annotated[int, Field(ge=1, le=MAX_HIDDEN_UNITS)], ...] = Field(
        default=(500, 500),
        min_length=1,
        max_length=MAX_HIDDEN_LAYERS,
        description="Widths of the hidden ReLU layers of both actor and critic [units]: "
        f"1 to {MAX_HIDDEN_LAYERS} layers of 1 to {MAX_HIDDEN_UNITS} units.",
    )
    variance_offset: float = Field(
        default=0.04,
        gt=0.0,
        description="Added to softplus(.) to get the Gaussian's variance (sigma^2, not "
        "sigma); keeps exploration alive. sigma >= sqrt(0.04) = 0.2 in action units.",
    )
    initial_variance: float | None = Field(
        default=None,
        gt=0.0,
        description="Variance of the fresh policy (its variance head's bias is set so that "
        "softplus(bias) + variance_offset equals it); must exceed variance_offset. null = "
        "softplus(0) + variance_offset (~0.73, sigma ~0.86 in action units).",
    )
    gamma: float = Field(default=0.99, gt=0.0, lt=1.0, description="Discount factor [1].")
    t_max: int = Field(
        default=40, ge=1, description="Max env steps per rollout before an update [steps]."
    )
    lr_actor: float = Field(default=1e-4, gt=0.0, description="Actor learning rate.")
    lr_critic: float = Field(default=5e-5, gt=0.0, description="Critic learning rate.")
    rmsprop_alpha: float = Field(
        default=0.99,
        gt=0.0,
        lt=1.0,
        description="RMSprop smoothing constant of the squared-gradient average.",
    )
    rmsprop_eps: float = Field(
        default=0.1,
        gt=0.0,
        description="RMSprop epsilon, added OUTSIDE the square root as in torch.optim.RMSprop "
        "(step = lr * g / (sqrt(avg g^2) + eps)). The paper gives none; 0.1 is the value of "
        "the A3C reference setups (ChainerRL's A3C example uses 0.1, there inside the root). "
        "It bounds the step by lr * |g| / 0.1 while the squared average is still small, "
        "which keeps the first updates of a fresh network tame.",
    )
    entropy_beta: float = Field(
        default=1e-4, ge=0.0, description="Weight of the policy entropy bonus."
    )
    max_grad_norm: float | None = Field(
        default=40.0,
        gt=0.0,
        description="Clip the global L2 norm of each network's gradient to this; null = off.",
    )
    value_loss_coef: float = Field(
        default=0.5, gt=0.0, description="Scale of the critic's squared error (see class doc)."
    )
    checkpoint_every: int = Field(
        default=20_000, ge=1, description="Save checkpoint.pt every this many global steps."
    )
    report_every: int = Field(
        default=5_000, ge=1, description="Write a progress.csv row every this many global steps."
    )
    training_reward: str | dict[str, Any] | None = Field(
        default=None,
        description="Reward the learner trains on (a preset name or an inline spec); null = "
        "the scenario's. Evaluation always scores with the scenario's reward.",
    )

    training_guard_penalty: float | None = Field(
        default=None,
        ge=0.0,
        description="Train behind the cut-in guard (sumo_rl_drive/policies/guard.py): "
        "lane changes in front of a faster car are overridden by lane keeping, and each "
        "overridden step's reward is lowered by this times the L1 distance between the "
        "policy's and the guard's action [1/action unit]. null = no guard (the paper's). "
        "Evaluation never applies it; --guard is its own option there.",
    )
    obs_normalization: bool = Field(
        default=False,
        description="Normalise observations by their running mean and std (merged from "
        "every rollout, kept in the networks' state, so checkpoints and evaluation carry "
        "it; clipped to ±5 std) before the networks. false = the env's fixed scaling only.",
    )
    action_frame: ActionFrame = Field(
        default="vehicle",
        description="Frame of the policy's lateral action (sumo_rl_drive/env/settings.py): "
        "'vehicle' (the paper's, a_y = 0 drives straight on), 'road' (a_y = 0 follows the "
        "road's curve), 'lane' (a_y is the track position the env's lane controller "
        "steers to) or 'lane-choice' (a_y picks a lane whose centre the controller holds: "
        "> +lane_choice_band passing, < -lane_choice_band traveling, between: the lane "
        "picked last). Part of the policy: evaluation builds the env with the checkpoint's "
        "frame.",
    )
    lane_choice_band: float = Field(
        default=LANE_CHOICE_BAND,
        ge=0.0,
        lt=1.0,
        description="'lane-choice' only: a lateral action within ±this keeps the lane "
        "picked last (the rule teachers' lane-centre actions are ±0.67; a wider band asks "
        "a bigger error of a copy before it changes lanes by mistake). Part of the policy, "
        "as action_frame.",
    )
    ray_angles_deg: tuple[float, ...] | None = Field(
        default=None,
        description="The observation's 10 edge rays [deg from straight ahead, + to the "
        "left]: ascending, symmetric about 0, within ±90. null = -90…+90 by 20 (the "
        "paper's). Part of the policy, as action_frame: evaluation builds the env with the "
        "checkpoint's fan.",
    )

    curvature_preview_m: tuple[float, ...] | None = Field(
        default=None,
        description="Window edges [m ahead of the car] of the curvature preview appended "
        "to the observation: each window's mean road curvature, as a driver with the map "
        "sees it (sumo_rl_drive/env/preview.py); 2 to 33 edges ascending within 0-1000. "
        "null = none (the paper's observation). Part of the policy, as ray_angles_deg.",
    )
    lane_neighbours: bool = Field(
        default=False,
        description="Append the lane block to the observation: for the traveling and the "
        "passing lane the nearest observed car ahead and behind (presence, bumper gap, "
        "relative speed; sumo_rl_drive/env/observation.py), the car slots sorted by lane. "
        "false = the paper's observation. Part of the policy, as ray_angles_deg.",
    )

    @property
    def observation(self) -> ObservationSettings:
        """The observation's optional parts, as the env takes them."""
        return ObservationSettings(
            self.ray_angles_deg, self.curvature_preview_m, self.lane_neighbours
        )

    @field_validator("ray_angles_deg")
    @classmethod
    def _ray_fan(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        ray_fan(v)  # ValueError naming what is wrong
        return v

    @field_validator("curvature_preview_m")
    @classmethod
    def _preview(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        preview_edges(v)  # ValueError naming what is wrong
        return v

    @model_validator(mode="after")
    def _initial_variance_above_offset(self) -> AgentConfig:
        if self.initial_variance is not None and self.initial_variance <= self.variance_offset:
            raise ValueError(
                f"initial_variance {self.initial_variance} must exceed variance_offset "
                f"{self.variance_offset}"
            )
        return self

    @field_validator("training_reward")
    @classmethod
    def _reward(cls, v: str | dict[str, Any] | None) -> str | dict[str, Any] | None:
        if v is not None:
            from sumo_rl_drive.reward import load_reward

            try:
                load_reward(v, source="training_reward")
            except ConfigError as e:
                raise ValueError(str(e)) from None
        return v


def load_agent(path: str | Path) -> AgentConfig:
    """Load an :class:`AgentConfig` from a YAML mapping; missing keys take the defaults.

    Raises:
        ConfigError: one line naming the file, the offending field and what is allowed.
    """
    path = Path(path)
    return agent_from_dict(read_yaml_mapping(path, "agent", empty_ok=True), source=str(path))


def agent_from_dict(raw: dict[str, Any], source: str = "<agent>") -> AgentConfig:
    """Validate a dict into an :class:`AgentConfig`; errors name ``source`` and the field."""
    try:
        return AgentConfig.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {describe_validation_error(exc, AgentConfig)}") from exc
