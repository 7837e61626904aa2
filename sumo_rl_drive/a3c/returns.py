"""n-step discounted returns and advantages of one A3C rollout.

For a rollout of rewards ``r_0 .. r_{T-1}`` ending in state ``s_T``::

    R_t = r_t + gamma * R_{t+1},   R_T = bootstrap_value
    A_t = R_t - V(s_t)

``bootstrap_value`` is ``V(s_T)`` when the rollout was cut by ``t_max``, by the step
budget or by the episode's time limit (truncation: ``s_T`` is not terminal), and ``0``
when the episode terminated (collision, leaving the road).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def bootstrap_value(terminated: bool, value_of_last_state: float) -> float:
    """``0`` after a terminal transition, else ``V(s_T)`` (time limit or rollout cut)."""
    return 0.0 if terminated else float(value_of_last_state)


def n_step_returns(
    rewards: Sequence[float] | NDArray[np.floating], bootstrap_value: float, gamma: float
) -> NDArray[np.float64]:
    """Discounted n-step returns, shape ``(T,)``, same units as the rewards."""
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim != 1:
        raise ValueError(f"rewards must be 1-D, got shape {r.shape}")
    out = np.empty_like(r)
    running = float(bootstrap_value)
    for t in range(r.shape[0] - 1, -1, -1):
        running = r[t] + gamma * running
        out[t] = running
    return out


def advantages(
    returns: NDArray[np.floating], values: Sequence[float] | NDArray[np.floating]
) -> NDArray[np.float64]:
    """``A_t = R_t - V(s_t)``, shape ``(T,)``."""
    ret = np.asarray(returns, dtype=np.float64)
    val = np.asarray(values, dtype=np.float64)
    if ret.shape != val.shape:
        raise ValueError(f"returns {ret.shape} and values {val.shape} differ in shape")
    return ret - val
