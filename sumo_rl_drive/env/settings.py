"""Settings of the highway env that a policy is trained in and must be driven in.

``action_frame`` says what the lateral action means. ``"vehicle"`` (the paper's): ``a_y``
is the lateral acceleration in the ego's frame, so ``a_y = 0`` drives straight on.
``"road"``: the road's centripetal acceleration at the ego, ``v²·κ``, is added to the
scaled ``a_y``, so ``a_y = 0`` follows the curve and the policy steers relative to the
lane. Agent files set it (``AgentConfig.action_frame``), checkpoints carry it, and
:func:`sumo_rl_drive.policies.trained.policy_env` builds the env in a checkpoint's frame.
"""

from __future__ import annotations

from typing import Literal, get_args

ActionFrame = Literal["vehicle", "road"]
ACTION_FRAMES: tuple[str, ...] = get_args(ActionFrame)

EgoDriver = Literal["policy", "sumo"]
"""Who drives the ego: the policy's actions, or SUMO's own models (the ``sumo`` baseline)."""
EGO_DRIVERS: tuple[str, ...] = get_args(EgoDriver)
