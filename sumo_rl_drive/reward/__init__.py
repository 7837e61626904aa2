"""The process-oriented reward scheme (paper §3; docs/design.md, Reward) as a declarative library.

A reward is a :class:`RewardSpec`: terms of (evaluation item, evaluation function,
parameters), loaded from a preset name or an inline mapping by :func:`load_reward` and
checked against :data:`ITEMS` and :data:`FUNCTIONS` at load time. Each step,
``spec.evaluate(StepData(...))`` computes each item once, maps it to ``e_k ∈ [0, 1]`` and
multiplies into ``r_tmp``; ``spec.reward(r_tmp, terminated)`` applies the terminal rule
``r_tmp / (1 - γ)``.

Typos in the paper's equations, corrected here:

- risk: the paper prints ``exp(x²/400 + y²/3)``; the minus sign is missing. Here
  ``risk = Σ_k exp(-(x_k²/400 + y_k²/3))``, which falls with distance and is ≈ 0.1 at
  30 m ahead in the same lane, where the paper's car starts to change lanes.
- highway e1, second piece: ``(p_t0.5)`` is ``(p_t + 0.5)`` (distance to o1 = -0.5).
- highway e2: ``-≤f_2<1`` is ``-1 ≤ a_x < 1`` (band with τ = (-1, 1)).
- circuit e2, third piece: ``exp(-(a_x+10)²/20)`` for ``a_x ≥ 10`` is
  ``exp(-(a_x-10)²/20)``; otherwise the function jumps from 1 to ~0 at the threshold.
"""

from __future__ import annotations

from sumo_rl_drive.reward.functions import (
    FUNCTIONS,
    EvalFunction,
    asymmetric_target,
    band,
    lower_threshold,
    target,
    two_targets,
    upper_threshold,
    validate_params,
)
from sumo_rl_drive.reward.items import ITEMS, Item, StepData
from sumo_rl_drive.reward.presets import PRESETS
from sumo_rl_drive.reward.spec import RewardSpec, RewardTerm, RewardTerms, load_reward

__all__ = [
    "FUNCTIONS",
    "ITEMS",
    "PRESETS",
    "EvalFunction",
    "Item",
    "RewardSpec",
    "RewardTerm",
    "RewardTerms",
    "StepData",
    "asymmetric_target",
    "band",
    "load_reward",
    "lower_threshold",
    "target",
    "two_targets",
    "upper_threshold",
    "validate_params",
]
