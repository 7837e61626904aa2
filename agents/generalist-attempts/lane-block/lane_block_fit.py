"""Offline check of the lane block (session 14): does a network copy the cruise rule
better when the observation also holds, per lane, the nearest car ahead and behind?

Drives ``EPISODES`` 30 s episodes of routes/generalist.yaml with a lane-frame student
(action noise 0.1), labels every state with the cruise rule, then fits two 500x500 ReLU
networks (L1, lateral weight 4, Adam 1e-3, 15 epochs) on 4 of 5 episodes: the paper's 62
inputs, and the same plus the lane block computed from the env's surroundings. Prints
the held-out error per epoch ("lane-wrong": the fitted lateral action names the other
lane than the label). Run from outside the repo with the repo on PYTHONPATH:

    python lane_block_fit.py STUDENT.pt 150 > lane_block_fit.log
"""

from __future__ import annotations

import math
import sys

import numpy as np
import torch

from sumo_rl_drive.a3c.checkpoint import read_checkpoint
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.builtin import resolve_scenario
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.observation import lane_neighbours
from sumo_rl_drive.policies.cruise import CruiseDriver
from sumo_rl_drive.policies.trained import policy_env
from sumo_rl_drive.scenario_set import load_scenario_or_set
from sumo_rl_drive.sim.cars import CAR_LENGTH_M


def lane_block(env: HighwayCruiseEnv) -> list[float]:
    near = env.surroundings
    assert near is not None
    half = (env.params.length + CAR_LENGTH_M) / 2
    return lane_neighbours(near.xy[:, 0].tolist(), near.rel_speed.tolist(), near.lanes, half)


def collect(student_path: str, episodes: int) -> tuple[np.ndarray, ...]:
    ckpt = read_checkpoint(student_path)
    actor, _ = build_models(ckpt.obs_size, ckpt.action_size, ckpt.agent)
    actor.load_state_dict(ckpt.payload["actor"])
    env = policy_env(ckpt, load_scenario_or_set(resolve_scenario("generalist")).with_length(30.0))
    rng = np.random.default_rng(0)
    xs, blocks, labels, episode = [], [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=50000 + ep)
        teacher = CruiseDriver()
        while True:
            with torch.no_grad():
                own = actor(torch.as_tensor(obs))[0].numpy()
            xs.append(obs)
            blocks.append(lane_block(env))
            labels.append(teacher.act(env))
            episode.append(ep)
            action = np.clip(own + 0.1 * rng.standard_normal(2), -1, 1)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    env.close()
    return tuple(map(np.asarray, (xs, blocks, labels, episode)))


def fit(inputs: np.ndarray, labels: np.ndarray, test: np.ndarray, name: str) -> None:
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Linear(inputs.shape[1], 500), torch.nn.ReLU(),
        torch.nn.Linear(500, 500), torch.nn.ReLU(), torch.nn.Linear(500, 2),
    )  # fmt: skip
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    x = torch.as_tensor(inputs[~test], dtype=torch.float32)
    y = torch.as_tensor(labels[~test], dtype=torch.float32)
    x_test, y_test = torch.as_tensor(inputs[test], dtype=torch.float32), labels[test]
    weight = torch.tensor([1.0, 4.0])
    for epoch in range(15):
        order = torch.randperm(len(x))
        for i in range(0, len(x), 256):
            idx = order[i : i + 256]
            mean = (2 / math.pi) * torch.atan(net(x[idx]))
            loss = (weight * (mean - y[idx]).abs()).sum(1).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            pred = ((2 / math.pi) * torch.atan(net(x_test))).numpy()
        err = np.abs(pred - y_test).mean(0)
        wrong = np.mean(np.sign(pred[:, 1]) != np.sign(y_test[:, 1]))
        print(f"{name} epoch {epoch}: test |ex| {err[0]:.3f} |ey| {err[1]:.3f} "
              f"lane-wrong {wrong:.4f}", flush=True)  # fmt: skip


def main() -> None:
    torch.set_num_threads(1)
    obs, blocks, labels, episode = collect(sys.argv[1], int(sys.argv[2]))
    print("samples", len(obs), flush=True)
    test = episode % 5 == 0
    fit(obs, labels, test, "raw")
    fit(np.concatenate([obs, blocks], 1), labels, test, "raw+lanes")


if __name__ == "__main__":
    main()
