"""The SUMO-free toy env of ``helpers`` keeps the real env's contract."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import DT, ToyDriveEnv


def test_toy_env_passes_gymnasium_check() -> None:
    check_env(ToyDriveEnv(), skip_render_check=True)


def test_toy_env_same_seed_same_rollout() -> None:
    def rollout(seed: int) -> list[float]:
        env = ToyDriveEnv()
        obs, _ = env.reset(seed=seed)
        out = list(obs)
        for _ in range(20):
            obs, r, term, trunc, _ = env.step(np.array([0.3, -0.2], dtype=np.float32))
            out += [*obs, r]
            if term or trunc:
                break
        return out

    assert rollout(3) == rollout(3)
    assert rollout(3) != rollout(4)


@pytest.mark.parametrize(
    ("action", "end"),
    [((1.0, 0.0), "collision"), ((0.0, 1.0), "offroad"), ((0.0, 0.0), "time_limit")],
)
def test_toy_env_ends(action: tuple[float, float], end: str) -> None:
    env = ToyDriveEnv(max_steps=30)
    env.reset(seed=0)
    for _ in range(30):
        _, _, term, trunc, info = env.step(np.array(action, dtype=np.float32))
        if term or trunc:
            break
    got = "collision" if info["collision"] else "offroad" if info["offroad"] else "time_limit"
    assert got == end
    assert term == (end != "time_limit") and trunc == (end == "time_limit")
    assert info["sim_time_s"] == pytest.approx(env._t * DT)
