"""Settings of the highway env that a policy is trained in and must be driven in.

``action_frame`` says what the lateral action means. ``"vehicle"`` (the paper's): ``a_y``
is the lateral acceleration in the ego's frame, so ``a_y = 0`` drives straight on.
``"road"``: the road's centripetal acceleration at the ego, ``v²·κ``, is added to the
scaled ``a_y``, so ``a_y = 0`` follows the curve and the policy steers relative to the
lane. ``"lane"``: ``a_y`` is the track position the car steers to (the paper's ``p``,
-1/+1 at the traveling/passing-side edge, scaled so that ``a_y = ±1`` keeps the car's
side on the road): the env's lane controller (the road's ``v²·κ`` at the ego plus a
PD on the offset and its rate, the ``keep-lane`` rule's gains, within the ``a_y`` action
scale) turns it into the lateral acceleration, so ``a_y`` held still holds a line and an
error in it is an offset, not a drift. ``"lane-choice"``: ``a_y`` picks a lane and the
lane controller steers to its centre: above ``+band`` the passing lane, below ``-band`` the
traveling lane, in between the lane picked last (at reset the one the ego starts in; the
band is the env's ``lane_choice_band``, default ``LANE_CHOICE_BAND``). A policy's small
lateral errors then cost nothing, and one torn between the lanes keeps the one it is in
instead of driving on the lane line. Agent files set both (``AgentConfig.action_frame``,
``AgentConfig.lane_choice_band``), checkpoints carry them, and
:func:`sumo_rl_drive.policies.trained.policy_env` builds the env in a checkpoint's frame.

:class:`ObservationSettings` says what the observation holds besides the paper's 54
items (its edge-ray fan, the curvature preview, the lane block); like the action frame it
is part of a policy: agent files set it (``AgentConfig.observation``) and every env a
checkpoint drives is built with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from sumo_rl_drive.env.observation import LANE_NEIGHBOUR_ITEMS, OBS_SIZE
from sumo_rl_drive.env.preview import preview_size

ActionFrame = Literal["vehicle", "road", "lane", "lane-choice"]
ACTION_FRAMES: tuple[str, ...] = get_args(ActionFrame)
LANE_FRAMES: tuple[str, ...] = ("lane", "lane-choice")
"""The frames whose lateral action the env's lane controller turns into ``a_y``."""
LANE_CHOICE_BAND = 0.25
"""``lane-choice``: a lateral action within ±this keeps the lane picked last (the default
of ``AgentConfig.lane_choice_band``; the rule drivers' lane-centre actions are ±0.67)."""

EgoDriver = Literal["policy", "sumo"]
"""Who drives the ego: the policy's actions, or SUMO's own models (the ``sumo`` baseline)."""
EGO_DRIVERS: tuple[str, ...] = get_args(EgoDriver)


@dataclass(frozen=True)
class ObservationSettings:
    """The observation's optional parts (:mod:`sumo_rl_drive.env.observation`); the
    defaults are the paper's 54 items."""

    ray_angles_deg: tuple[float, ...] | None = None  # the edge rays' fan (None: the paper's)
    curvature_preview_m: tuple[float, ...] | None = None  # the preview's window edges [m]
    lane_neighbours: bool = False  # the lane block: per lane the nearest car ahead, behind

    def __post_init__(self) -> None:  # lists as tuples of floats: hashable, comparable
        for name in ("ray_angles_deg", "curvature_preview_m"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(float(v) for v in value))

    @property
    def size(self) -> int:
        """The observation's length."""
        lanes = LANE_NEIGHBOUR_ITEMS if self.lane_neighbours else 0
        return OBS_SIZE + preview_size(self.curvature_preview_m) + lanes

    def record(self) -> dict[str, list[float] | bool | None]:
        """As plain values, for evaluation.yaml and the like."""
        rays, preview = self.ray_angles_deg, self.curvature_preview_m
        return {
            "ray_angles_deg": None if rays is None else list(rays),
            "curvature_preview_m": None if preview is None else list(preview),
            "lane_neighbours": self.lane_neighbours,
        }


PAPER_OBSERVATION = ObservationSettings()
"""The paper's observation: its ray fan, no preview, no lane block."""
