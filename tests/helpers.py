"""Helpers shared by the test modules: the repository's paths, a SUMO-free toy env with the
real env's contract, and fresh A3C networks with their optimizers.

``tests/`` is on ``sys.path`` (``pythonpath`` in pyproject.toml), so test modules import
this as ``helpers``, and spawned trainer workers can unpickle ``toy_factory`` partials.
"""

from __future__ import annotations

import functools
import math
import os
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NETWORKS = ROOT / "networks"
ROUTES = ROOT / "routes"
LEFT_NET = NETWORKS / "ring-r200-lefthand.net.xml"
RIGHT_NET = NETWORKS / "ring-r200-righthand.net.xml"

V_TARGET = 30.0  # [m/s]
V_CRASH = 45.0  # [m/s]: "collision" above this speed
Y_EDGE = 1.5  # [m]: "offroad" beyond this lateral offset
DT = 0.1  # [s]


class ToyDriveEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Drive at 30 m/s and keep the lane centre.

    State: speed ``v`` [m/s] and lateral offset ``y`` [m]. Action ``(a_x, a_y)`` in [-1, 1]:
    ``v += 2 a_x`` and ``y += 0.3 a_y`` per 0.1 s step. Reward
    ``exp(-(v - 30)^2 / 50) * exp(-y^2 / 0.5)`` in [0, 1]. Terminates on "collision"
    (v > 45) or "offroad" (|y| > 1.5); truncates after ``max_steps``.

    Fault injection for the trainer tests: ``nan_after`` makes the reward NaN from that
    many steps of this env instance on; ``die_after`` makes the process exit abruptly;
    ``hang_on_close`` makes ``close()`` of an env that has stepped never return.
    ``step_s`` makes every step take at least that long [s]: a test that kills a worker
    mid-run needs the run to outlast the trainer's noticing, on however fast a machine.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        max_steps: int = 100,
        nan_after: int | None = None,
        die_after: int | None = None,
        hang_on_close: bool = False,
        step_s: float = 0.0,
    ) -> None:
        self.observation_space = gymnasium.spaces.Box(-5.0, 5.0, (3,), np.float32)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.max_steps = max_steps
        self.nan_after = nan_after
        self.die_after = die_after
        self.hang_on_close = hang_on_close
        self.step_s = step_s
        self.total_steps = 0
        self._v = V_TARGET
        self._y = 0.0
        self._t = 0

    def _obs(self) -> np.ndarray:
        obs = [(self._v - V_TARGET) / 10.0, self._y / Y_EDGE, self._t / self.max_steps]
        return np.clip(np.array(obs, dtype=np.float32), -5.0, 5.0)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._v = float(self.np_random.uniform(20.0, 40.0))
        self._y = float(self.np_random.uniform(-0.5, 0.5))
        self._t = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.step_s > 0:
            time.sleep(self.step_s)
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._v += 2.0 * a[0]
        self._y += 0.3 * a[1]
        self._t += 1
        self.total_steps += 1
        if self.die_after is not None and self.total_steps >= self.die_after:
            os._exit(3)  # an env crash that takes the process down
        collision = self._v > V_CRASH
        offroad = abs(self._y) > Y_EDGE
        reward = math.exp(-((self._v - V_TARGET) ** 2) / 50.0) * math.exp(-(self._y**2) / 0.5)
        if collision or offroad:
            reward = 0.0
        if self.nan_after is not None and self.total_steps >= self.nan_after:
            reward = float("nan")
        info = {
            "speed_kmh": self._v * 3.6,
            "collision": collision,
            "offroad": offroad,
            "sim_time_s": self._t * DT,
        }
        truncated = self._t >= self.max_steps and not (collision or offroad)
        return self._obs(), reward, collision or offroad, truncated, info

    def close(self) -> None:
        while self.hang_on_close and self.total_steps > 0:
            time.sleep(1.0)


def make_toy_env(seed: int, **kwargs: Any) -> ToyDriveEnv:
    """``env_factory`` for the trainer (``seed`` is applied at the first ``reset``)."""
    return ToyDriveEnv(**kwargs)


def toy_factory(**kwargs: Any) -> functools.partial[ToyDriveEnv]:
    """A picklable factory with options, e.g. ``toy_factory(nan_after=500)``."""
    return functools.partial(make_toy_env, **kwargs)


def shared_models(agent: Any, obs_size: int, action_size: int, lr: float = 1e-3) -> Any:
    """Fresh A3C networks and SharedRMSprop optimizers for ``agent`` (not in shared memory)."""
    from sumo_rl_drive.a3c.networks import build_models
    from sumo_rl_drive.a3c.shared_models import SharedModels
    from sumo_rl_drive.a3c.shared_rmsprop import SharedRMSprop

    actor, critic = build_models(obs_size, action_size, agent)
    return SharedModels(
        actor,
        critic,
        SharedRMSprop(actor.parameters(), lr=lr),
        SharedRMSprop(critic.parameters(), lr=lr),
    )


def toy_evaluator(
    actor_state: dict[str, Any], agent: Any, obs_size: int, action_size: int
) -> list[Any]:
    """A periodic-evaluation evaluator on the toy env: 3 deterministic episodes."""
    import torch

    from sumo_rl_drive.a3c.checkpoint import PolicyActor
    from sumo_rl_drive.a3c.networks import build_models
    from sumo_rl_drive.a3c.periodic_eval import EvalResult

    torch.set_num_threads(1)
    actor, _ = build_models(obs_size, action_size, agent)
    actor.load_state_dict(actor_state)
    policy, env = PolicyActor(actor), ToyDriveEnv(max_steps=50)
    returns, ends, sim = [], {"collision": 0, "offroad": 0}, 0.0
    for k in range(3):
        obs, _ = env.reset(seed=100 + k)
        ret, done, info = 0.0, False, {}
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            ret, done = ret + reward, terminated or truncated
        returns.append(ret)
        sim += info["sim_time_s"]
        for end in ends:
            ends[end] += bool(info[end])
    rate = 1000.0 * ends["collision"] / sim
    return [EvalResult("toy", 3, sum(returns) / 3, ends["collision"], ends["offroad"], rate, 99.0)]


def stand_in_env(
    geometry: Any,
    s0: float,
    ego_d: float,
    speed: float,
    *others: tuple[float, int, float],
    drift: float = 0.0,
) -> Any:
    """What the rule drivers read of a highway env, without SUMO: the ego at ring position
    ``s0``, ``ego_d`` off the centreline, heading ``drift`` rad off the road, at
    ``speed``; other cars as (ring distance from the ego [m], lane, speed), on their lane
    centres. Actions as in left-hand traffic, vehicle frame, scales 3 and 6 m/s²."""
    from types import SimpleNamespace

    from sumo_rl_drive.env.observation import surroundings
    from sumo_rl_drive.sim.bridge import CarState
    from sumo_rl_drive.vehicle.model import VehicleState

    g, ego_len = geometry, 4.8
    x, y, h = g.point_at(s0, ego_d)
    ego = VehicleState(x, y, h + drift, speed)
    cars = {}
    for k, (ds, lane, car_speed) in enumerate(others):
        cx, cy, ch = g.point_at(s0 + ds, g.lane_centre_d(lane))
        front = (cx + 2.5 * math.cos(ch), cy + 2.5 * math.sin(ch))  # SUMO's front bumper
        cars[f"c{k}"] = CarState(*front, ch, car_speed, lane)
    lane = 0 if g.lane_offset(ego_d) < 0 else 1
    return SimpleNamespace(
        geometry=g,
        ego=SimpleNamespace(state=ego),
        surroundings=surroundings(ego, ego_len, lane, cars),
        params=SimpleNamespace(length=ego_len),
        episode_steps=5,
        action_frame="vehicle",
        action_for=lambda a_x, a_y: (a_x / 3.0, a_y / 6.0),
        lateral_accel_of=lambda action: float(np.clip(action[1], -1, 1)) * 6.0,
    )
