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
error in it is an offset, not a drift. Agent files set it (``AgentConfig.action_frame``),
checkpoints carry it, and :func:`sumo_rl_drive.policies.trained.policy_env` builds the env
in a checkpoint's frame.
"""

from __future__ import annotations

from typing import Literal, get_args

ActionFrame = Literal["vehicle", "road", "lane"]
ACTION_FRAMES: tuple[str, ...] = get_args(ActionFrame)

EgoDriver = Literal["policy", "sumo"]
"""Who drives the ego: the policy's actions, or SUMO's own models (the ``sumo`` baseline)."""
EGO_DRIVERS: tuple[str, ...] = get_args(EgoDriver)
