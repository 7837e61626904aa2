"""Distil the cut-in guard into a trained actor (DAgger), so the network alone holds back.

The teacher is the checkpoint's own policy (mean action) behind the :class:`CutInGuard`;
the student starts as a copy of it. Each round the student drives (its mean action plus
a little Gaussian noise, no guard), every visited observation is labelled with the
teacher's action in that state, and the student's mean is regressed onto all labels
collected so far. Only states where the guard would override change the labels, so the
student keeps the policy's driving and learns where to hold its lane. The trunk and the
mean head are fitted; the variance head's weights, the critic and the optimizer
statistics stay the checkpoint's.
"""

from __future__ import annotations

import copy
import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from sumo_rl_drive.a3c.checkpoint import Checkpoint, read_checkpoint
from sumo_rl_drive.a3c.networks import Actor, build_models
from sumo_rl_drive.atomic import atomic_open, atomic_write_text
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.evaluation.guard import CutInGuard
from sumo_rl_drive.scenario import load_scenario


@dataclass(frozen=True)
class DistilConfig:
    """How much to drive and how to fit; seeds ``seed ...`` are the rounds' episodes."""

    rounds: int = 8
    episodes_per_round: int = 40
    seed: int = 3000
    action_noise: float = 0.1  # sigma of the student's exploration while collecting [1]
    epochs: int = 8  # passes over the aggregated data after each round
    batch_size: int = 256
    lr: float = 1e-4  # Adam
    override_weight: float = 30.0  # loss weight of the samples the guard relabelled
    # the teacher's guard also blocks an action pushing toward the other lane this hard
    # [m/s²]: the student waits in its lane without moving, where a guard that judges by
    # motion alone would label the teacher's full throttle and it rear-ends its leader
    anticipate_mps2: float = 0.5
    # the teacher's guard's time gate [s]: 1 s more than evaluate --guard's, a margin for
    # the student's fit, which blends "go" and "wait" near the gate
    gate_s: float = 4.0


@dataclass(frozen=True)
class RoundReport:
    round: int
    steps: int  # env steps driven by the student this round
    override_share: float  # share of this round's steps the guard relabelled
    collisions: int  # episodes of this round that ended in a collision
    offroad: int
    loss: float  # weighted MSE after the round's fit


def distil_guard(
    checkpoint: str | Path, scenario: str | Path, out: Path, cfg: DistilConfig = DistilConfig()
) -> list[RoundReport]:
    """Write ``out``: the checkpoint with its actor replaced by the distilled student, and
    one row per round in ``out`` with the suffix ``.csv``. ``scenario`` is driven with the
    checkpoint's action frame; the rounds' episodes have seeds ``cfg.seed`` onward.

    Raises:
        ConfigError: bad counts, or ``out`` is the checkpoint itself.
        CheckpointError: the checkpoint cannot be read.
    """
    if cfg.rounds < 1 or cfg.episodes_per_round < 1:
        raise ConfigError(
            f"distil: --rounds {cfg.rounds} and --episodes {cfg.episodes_per_round} must be >= 1"
        )
    if out.resolve() == Path(checkpoint).resolve():
        raise ConfigError(f"distil: --out {out} would overwrite the checkpoint it starts from")
    ckpt = read_checkpoint(checkpoint)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one core per process, as the workers; faster for one sample
    try:
        return _distil(ckpt, checkpoint, scenario, out, cfg)
    finally:
        torch.set_num_threads(threads)


def _distil(
    ckpt: Checkpoint, checkpoint: str | Path, scenario: str | Path, out: Path, cfg: DistilConfig
) -> list[RoundReport]:
    teacher, _ = build_models(ckpt.obs_size, ckpt.action_size, ckpt.agent)
    teacher.load_state_dict(ckpt.payload["actor"])
    teacher.eval()
    student = copy.deepcopy(teacher)
    env = HighwayCruiseEnv(load_scenario(scenario), action_frame=ckpt.agent.action_frame)
    guard = CutInGuard(gate_s=cfg.gate_s, anticipate_mps2=cfg.anticipate_mps2)
    rng = np.random.default_rng(cfg.seed)
    fitted = [*student.trunk.parameters(), *student.mean_head.parameters()]
    opt = torch.optim.Adam(fitted, lr=cfg.lr)
    obs_all: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    weights: list[float] = []
    reports = []
    try:
        for r in range(cfg.rounds):
            first = len(obs_all)
            ends = {"collision": 0, "offroad": 0}
            for k in range(cfg.episodes_per_round):
                obs, _ = env.reset(seed=cfg.seed + r * cfg.episodes_per_round + k)
                done = False
                while not done:
                    with torch.no_grad():
                        x = torch.as_tensor(obs, dtype=torch.float32)
                        own = student(x)[0].numpy()
                        wanted = teacher(x)[0].numpy()
                    before = guard.overrides
                    label = guard.filter(np.clip(wanted, -1.0, 1.0), env)
                    obs_all.append(obs)
                    labels.append(label)
                    weights.append(cfg.override_weight if guard.overrides > before else 1.0)
                    noisy = own + cfg.action_noise * rng.standard_normal(own.shape)
                    obs, _, term, trunc, info = env.step(np.clip(noisy, -1.0, 1.0))
                    done = term or trunc
                ends["collision"] += int(info["collision"])
                ends["offroad"] += int(info["offroad"] and not info["collision"])
            new = weights[first:]
            loss = _fit(student, obs_all, labels, weights, opt, cfg, rng)
            share = sum(w > 1.0 for w in new) / len(new)
            reports.append(
                RoundReport(r, len(new), share, ends["collision"], ends["offroad"], loss)
            )
    finally:
        env.close()
    payload = dict(ckpt.payload)
    payload["actor"] = {k: v.detach().clone() for k, v in student.state_dict().items()}
    payload["distilled"] = {
        "from": str(checkpoint),
        "from_sha256": hashlib.sha256(Path(checkpoint).read_bytes()).hexdigest(),
        "scenario": str(Path(scenario).resolve()),
        "config": asdict(cfg),
        "rounds": [asdict(rep) for rep in reports],
    }
    with atomic_open(out) as f:
        torch.save(payload, f)
    table = pd.DataFrame([asdict(rep) for rep in reports])
    atomic_write_text(out.with_suffix(".csv"), table.to_csv(index=False))
    return reports


def _fit(
    student: Actor,
    obs: list[np.ndarray],
    labels: list[np.ndarray],
    weights: list[float],
    opt: torch.optim.Optimizer,
    cfg: DistilConfig,
    rng: np.random.Generator,
) -> float:
    """Weighted MSE of the student's mean on all data; returns the last epoch's loss."""
    x = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
    y = torch.as_tensor(np.asarray(labels), dtype=torch.float32)
    w = torch.as_tensor(np.asarray(weights), dtype=torch.float32)
    total = 0.0
    for _ in range(cfg.epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        total = 0.0
        for i in range(0, len(x), cfg.batch_size):
            idx = order[i : i + cfg.batch_size]
            mean, _ = student(x[idx])
            loss = (w[idx, None] * (mean - y[idx]) ** 2).sum() / w[idx].sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
    return total / len(x)
