"""How checkpoints start the five risky and five safe episodes of the 100-start check.

Usage: python scripts/start_decisions.py CHECKPOINT [CHECKPOINT ...]

Seeds 2010, 2043, 2057, 2069 and 2094 of ``routes/highway.yaml`` (validation seeds, see
``select_snapshot.py``) start with a 130 km/h car closing from behind in the passing
lane; ``agents/highway-a3c.pt`` moves over in front of it and is hit in each. Seeds
2001-2005 start without one. For each checkpoint (mean action, first 3 s) prints the
global step, the mean lateral action over the first second on both sets (negative: toward
the passing lane) and how each episode went: ``C`` collision, ``O`` off the road, ``.``
still driving at 3 s.
"""

from __future__ import annotations

import sys

import numpy as np

from sumo_rl_drive.a3c.checkpoint import PolicyActor, load_policy
from sumo_rl_drive.env.highway import HighwayCruiseEnv

SCENARIO = "routes/highway.yaml"
RISKY = (2010, 2043, 2057, 2069, 2094)
SAFE = (2001, 2002, 2003, 2004, 2005)
STEPS = 30  # 3 s


def starts(env: HighwayCruiseEnv, policy: PolicyActor, seeds: tuple[int, ...]) -> tuple[float, str]:
    """Mean first-second lateral action over ``seeds`` and one outcome letter per seed."""
    lateral, ends = [], ""
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        actions: list[float] = []
        info: dict[str, object] = {}
        for _ in range(STEPS):
            action = policy.act(obs)
            actions.append(float(action[1]))
            obs, _, terminated, _, info = env.step(action)
            if terminated:
                break
        lateral.append(np.mean(actions[:10]))
        ends += "C" if info.get("collision") else "O" if info.get("offroad") else "."
    return float(np.mean(lateral)), ends


def main(checkpoints: list[str]) -> None:
    env: HighwayCruiseEnv | None = None
    print("global_step,risky_a_y,risky_ends,safe_a_y,safe_ends,checkpoint")
    try:
        for path in checkpoints:
            policy, meta = load_policy(path)
            if env is None:
                env = HighwayCruiseEnv(SCENARIO, action_frame=meta["agent"]["action_frame"])
            risky, risky_ends = starts(env, policy, RISKY)
            safe, safe_ends = starts(env, policy, SAFE)
            print(f"{meta['global_step']},{risky:.2f},{risky_ends},{safe:.2f},{safe_ends},{path}")
    finally:
        if env is not None:
            env.close()


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
