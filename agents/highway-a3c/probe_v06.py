"""Along a policy's own v06-sparse-fast episode (seed 1009), every 5 s: its longitudinal
action as driven, with the passing lane's cars taken out of its observation, with every
car taken out, and the cruise rule's label (session 18's diagnosis, main README).

    PYTHONPATH=. python agents/highway-a3c/probe_v06.py agents/highway-a3c-s17.pt
"""

import sys

import numpy as np
import torch

from sumo_rl_drive.a3c.checkpoint import read_checkpoint
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.env.observation import Surroundings, with_cars
from sumo_rl_drive.policies.cruise import CruiseDriver
from sumo_rl_drive.policies.trained import policy_env
from sumo_rl_drive.sim.cars import CAR_LENGTH_M

ckpt = read_checkpoint(sys.argv[1])
actor, _ = build_models(ckpt.obs_size, ckpt.action_size, ckpt.agent)
actor.load_state_dict(ckpt.payload["actor"])
actor.eval()
env = policy_env(ckpt, "routes/validation/v06-sparse-fast.yaml")
rule = CruiseDriver()
half = (env.params.length + CAR_LENGTH_M) / 2


def only(near: Surroundings, lanes: tuple[int, ...]) -> Surroundings:
    idx = [i for i, lane in enumerate(near.lanes) if lane in lanes]
    return Surroundings(
        tuple(near.ids[i] for i in idx),
        near.xy[idx].reshape(-1, 2),
        near.rel_speed[idx],
        tuple(near.lanes[i] for i in idx),
        near.leader_gap_m,
    )


def mean(obs: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return actor(torch.as_tensor(obs))[0].numpy()


obs, _ = env.reset(seed=1009)
errors = []
print("step  km/h  driven  no-passing  no-cars  rule")
for k in range(2000):
    action = np.clip(mean(obs), -1.0, 1.0)
    label = rule.act(env)
    errors.append(abs(action[0] - label[0]))
    if k % 50 == 0:
        near = env.surroundings
        side = env.geometry.lefthand
        no_passing = with_cars(obs, only(near, (0,)), side, True, half)
        no_cars = with_cars(obs, only(near, ()), side, True, half)
        print(
            f"{k:4d} {env.ego.state.speed * 3.6:6.1f} {action[0]:+7.2f} "
            f"{mean(no_passing)[0]:+11.2f} {mean(no_cars)[0]:+8.2f} {label[0]:+5.2f}"
        )
    obs, _, terminated, truncated, _ = env.step(action)
    if terminated or truncated:
        break
print(f"mean |driven - rule| (longitudinal, every step): {np.mean(errors):.3f}")
