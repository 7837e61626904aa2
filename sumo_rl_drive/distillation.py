"""Distil a teacher into a trained actor (DAgger), so the network alone drives like it.

Three teachers (``DistilConfig.teacher``):

- ``guard``: the checkpoint's own policy (mean action) behind the :class:`CutInGuard`, so
  the network alone holds back where the guard would have vetoed a cut-in;
- ``cruise``: the :class:`CruiseDriver` rule driver (curve speeds, overtaking), which
  knows nothing of the checkpoint; its first round is driven by the teacher itself (plus
  the exploration noise), so the data starts on the roads the student should drive;
- ``curve-speed``: the circuits' :class:`CurveSpeedDriver` (centreline at the fastest
  speed the tyres allow), likewise driving the first round, as a driver who sees as far
  as the edge rays, with a margin for the student's errors: cornering at
  :data:`TEACHER_LATERAL` of the grip, braking at :data:`TEACHER_BRAKING`, never faster
  than that brakes to a hairpin within what the student sees (:func:`teacher_preview_m`);
- ``racing-line``: the same teacher on the racing line
  (within ``|p| <= line_band``, by default
  :data:`~sumo_rl_drive.policies.curve_speed.RACING_LINE_P`), which uses the track's width.

The student starts as a copy of the checkpoint's actor (or as an agent file's fresh
networks, with a rule teacher). Each round the student drives (its
mean action plus a little Gaussian noise, no guard), every visited observation is labelled
with the teacher's action in that state, and the student's mean is regressed onto all
labels collected so far. With ``guard`` only states where the guard would override change
the labels, so the student keeps the policy's driving and learns where to hold its lane.
With ``mirror`` (circuits only) every label is also fitted in the state's mirror image
(:func:`~sumo_rl_drive.env.observation.mirror_observation`, the lateral action negated):
a left hairpin teaches the right one, twice the curves from the same ten courses.
With ``ignored_car_copies`` (cruise only) every state where the rule looked at no car but
its leader is also fitted on copies with the other cars moved, re-timed or gone
(:func:`ignored_cars_moved`), the same label: an invariance the rule has.
The trunk and the mean head are fitted; the variance head's weights, the critic, the
observation normalisation and the optimizer statistics stay the checkpoint's.
"""

from __future__ import annotations

import copy
import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
import torch

from sumo_rl_drive import output_files
from sumo_rl_drive.a3c.checkpoint import Checkpoint, fresh_checkpoint, read_checkpoint, seal
from sumo_rl_drive.a3c.config import AgentConfig, load_agent
from sumo_rl_drive.a3c.networks import Actor, build_models
from sumo_rl_drive.a3c.update import one_torch_thread
from sumo_rl_drive.atomic import atomic_open, atomic_write_text
from sumo_rl_drive.builtin import resolve_agent, resolve_checkpoint, resolve_scenario
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.observation import (
    N_CARS,
    RAY_RANGE_M,
    Surroundings,
    mirror_observation,
    with_cars,
)
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.policies.cruise import CruiseDriver
from sumo_rl_drive.policies.curve_speed import RACING_LINE_P, CurveSpeedDriver
from sumo_rl_drive.policies.guard import CutInGuard
from sumo_rl_drive.policies.trained import policy_env
from sumo_rl_drive.scenario import Scenario
from sumo_rl_drive.scenario_set import as_set, load_scenario_or_set
from sumo_rl_drive.seeds import check_seed
from sumo_rl_drive.sim.cars import CAR_LENGTH_M

LOSSES = ("mse", "l1", "smooth-l1")
SMOOTH_L1_BETA = 0.05
"""Where ``smooth-l1`` turns from squared to absolute [action units]: ~0.13 m of the lane
frame's line on the shipped 3.5 m lanes."""
ALONGSIDE_M = 30.0
"""``--alongside-weight``'s reach: a car of the other lane this near ahead or behind
(centre to centre) [m], where moving over crashes or cuts it off."""
TEACHER_LATERAL = 0.85
"""The curve-speed teacher's cornering, share of μg (the baseline's 0.9 left its students
no room: a student 0.5 m off the line and 0.5 m/s fast drifted off the track)."""
TEACHER_BRAKING = 0.85
"""The curve-speed teacher's braking, share of μg (the baseline's 0.6 needs 290 m from
250 km/h to a hairpin; this, with the preview's cap, fits in what the rays see)."""
TEACHER_MARGIN_M = 50.0
"""How much nearer than the student sees the curve-speed teacher plans to brake [m]
(~1 s at its top speed, 184 km/h with the rays alone) for a student that brakes late."""


def teacher_preview_m(agent: AgentConfig) -> float:
    """How far ahead the curve-speed teacher plans to brake [m]: as far as the student
    sees (the rays' reach, or its curvature preview's farthest edge) less the margin."""
    sight = max((RAY_RANGE_M, *(agent.curvature_preview_m or ())))
    return sight - TEACHER_MARGIN_M


@dataclass(frozen=True)
class DistilConfig:
    """How much to drive and how to fit; seeds ``seed ...`` are the rounds' episodes."""

    rounds: int = 8
    episodes_per_round: int = 60
    seed: int = 3000
    action_noise: float = 0.1  # sigma of the student's exploration while collecting [1]
    epochs: int = 8  # passes over the aggregated data after each round
    batch_size: int = 256
    lr: float = 1e-4  # Adam, the first round's fit
    lr_final: float | None = None  # the last round's (geometric in between); None: lr
    override_weight: float = 30.0  # loss weight of the samples the guard relabelled
    # the teacher's guard also blocks an action pushing toward the other lane this hard
    # [m/s²]: the student waits in its lane without moving, where a guard that judges by
    # motion alone would label the teacher's full throttle and it rear-ends its leader
    anticipate_mps2: float = 0.5
    # the teacher's guard's time gate [s]: 1 s more than evaluate --guard's, a margin for
    # the student's fit, which blends "go" and "wait" near the gate
    gate_s: float = 4.0
    length_s: float = 30.0  # episode length on every scenario [s]
    # extra short episodes per round: the first seconds after a start, where a student
    # that has just appeared next to the passing lane's traffic decides to move over,
    # are one state in 300 of a long episode
    starts_per_round: int = 80
    start_length_s: float = 6.0  # [s]
    teacher: Literal["guard", "cruise", "curve-speed", "racing-line"] = "guard"  # docstring
    # every episode starts anywhere on the road (ego.start.position_m: random), so that a
    # course's every curve is driven, not only those after its start line
    random_start: bool = False
    lateral_weight: float = 1.0  # loss weight of the lateral action against the longitudinal
    # a rule teacher's longitudinal label weighs 1 + this x its braking (-a_x, action
    # units): the few states where the student must brake hard (a slow car just ahead after
    # a wrong move) count as much as the many of steady driving; the lateral label weighs 1
    # (until session 14 the whole sample did, so the braking states' lane choice, "stay
    # behind", weighed more too)
    brake_weight: float = 0.0
    # a rule teacher's lateral label weighs 1 + this where a car of the other lane is
    # within ALONGSIDE_M: the rare states where the lane choice decides a crash (session
    # 14/15 students merged onto a car beside them) count more
    alongside_weight: float = 0.0
    # the error per action: squared (fits the labels' mean) or absolute (their median: where
    # a teacher's lane choice is not a function of the observation, one of the lanes);
    # smooth-l1 is absolute beyond SMOOTH_L1_BETA and squared within (the median too, but
    # the fit settles on it: under the absolute error's constant pull an L1 student's lane
    # line sat 0.03-0.1 (action units, quartiles) off the label, 0.1-0.25 m)
    loss: Literal["mse", "l1", "smooth-l1"] = "mse"
    mirror: bool = False  # also fit every sample's mirror image (module docstring; circuits)
    # the racing-line teacher's band, |p| <= this (p: -1 .. 1 edge to edge): a narrower line
    # leaves a student that strays from it more of the track
    line_band: float = RACING_LINE_P
    # the cruise teacher's label is also fitted on this many copies of each state where the
    # rule's action ignores every car but its leader (CruiseDriver.sees_only_its_leader),
    # the others in each moved, re-timed or gone (ignored_cars_moved): the student's speed
    # in the traveling lane should not follow cars the rule does not look at (session 17's
    # student held 112-113 km/h on v06 while a 150 km/h car passed, where the rule braked).
    # The state and its copies share its weight: the data's balance between the traveling
    # lane and the rest stays (session 18, one copy of the passing lane at full weight:
    # v06 met, but v09's passing-lane driving 2 km/h slower, 41 points under the target)
    ignored_car_copies: int = 0


@dataclass(frozen=True)
class RoundReport:
    """One DAgger round: what the student drove and how well it fits all labels so far."""

    round: int
    steps: int  # env steps driven by the student this round
    override_share: float  # share of this round's steps the guard relabelled (0: cruise)
    collisions: int  # episodes of this round that ended in a collision
    offroad: int
    loss: float  # the weighted MSE (or L1) after the round's fit
    disagreement: float  # mean |label - student's mean action| this round, both axes


def distil(
    checkpoint: str | Path | None,
    scenarios: Sequence[str | Path],
    out: Path,
    cfg: DistilConfig = DistilConfig(),
    agent: str | Path | None = None,
    on_round: Callable[[RoundReport], None] | None = None,
) -> list[RoundReport]:
    """Write ``out``: the checkpoint with its actor replaced by the distilled student, and
    one row per round in ``out`` with the suffix ``.csv``. Instead of a checkpoint, an
    ``agent`` file: the student starts as its fresh networks (initialised from
    ``cfg.seed``), and ``out`` is a step-0 checkpoint of that agent (only with a rule
    teacher: the guard's teacher is the checkpoint's policy). Each round's episodes are
    shared out over ``scenarios`` in turn (a set file stands for its members; driven
    with the checkpoint's action frame, ``cfg.length_s`` long, then
    ``cfg.starts_per_round`` of ``cfg.start_length_s``);
    they have seeds ``cfg.seed`` onward, the starts after all the long episodes. The
    checkpoint and the scenarios are files or shipped names (:mod:`sumo_rl_drive.builtin`).
    ``on_round`` is called with each round's report as soon as the round ends.

    Raises:
        ConfigError: bad counts, a seed outside :data:`~sumo_rl_drive.seeds.MAX_SEED` (also
            the last one, ``cfg.seed + rounds * (episodes + starts) - 1``), no scenario,
            ``out`` (or its ``.csv``) cannot be written or is the checkpoint itself.
            Also: both or neither of ``checkpoint`` and ``agent``, the guard teacher with
            an agent, an agent file that does not load, ``mirror`` with a scenario that
            is not a circuit.
        CheckpointError: the checkpoint cannot be read.
    """
    if (checkpoint is None) == (agent is None):
        raise ConfigError("distil: give --checkpoint or --agent (one of them)")
    if agent is not None and cfg.teacher == "guard":
        raise ConfigError(
            "distil: --agent needs a rule teacher (--teacher cruise, curve-speed or "
            "racing-line); the "
            "guard's teacher is a checkpoint's policy"
        )
    if cfg.rounds < 1 or cfg.episodes_per_round < 1 or cfg.starts_per_round < 0:
        raise ConfigError(
            f"distil: --rounds {cfg.rounds} and --episodes {cfg.episodes_per_round} must be"
            f" >= 1, --starts {cfg.starts_per_round} >= 0"
        )
    if not (math.isfinite(cfg.length_s) and cfg.length_s > 0):
        raise ConfigError(f"distil: --length {cfg.length_s} must be > 0 s")
    if not (math.isfinite(cfg.brake_weight) and cfg.brake_weight >= 0):
        raise ConfigError(f"distil: --brake-weight {cfg.brake_weight} must be >= 0")
    if not (math.isfinite(cfg.alongside_weight) and cfg.alongside_weight >= 0):
        raise ConfigError(f"distil: --alongside-weight {cfg.alongside_weight} must be >= 0")
    if cfg.ignored_car_copies < 0:
        raise ConfigError(f"distil: --ignored-car-copies {cfg.ignored_car_copies} must be >= 0")
    if cfg.ignored_car_copies and cfg.teacher != "cruise":
        raise ConfigError(
            "distil: --ignored-car-copies needs --teacher cruise (the rule that knows when "
            "it looks at its leader alone)"
        )
    if not (math.isfinite(cfg.line_band) and 0 < cfg.line_band < 1):
        raise ConfigError(f"distil: --line-band {cfg.line_band} must be in (0, 1)")
    if cfg.line_band != RACING_LINE_P and cfg.teacher != "racing-line":
        raise ConfigError("distil: --line-band needs --teacher racing-line (the line it bounds)")
    if cfg.loss not in LOSSES:
        raise ConfigError(f"distil: --loss {cfg.loss!r}: allowed {', '.join(LOSSES)}")
    if not (math.isfinite(cfg.lateral_weight) and cfg.lateral_weight > 0):
        raise ConfigError(f"distil: --lateral-weight {cfg.lateral_weight} must be > 0")
    rates = [cfg.lr] if cfg.lr_final is None else [cfg.lr, cfg.lr_final]
    if cfg.epochs < 1 or not all(math.isfinite(lr) and 0 < lr <= 1 for lr in rates):
        raise ConfigError(
            f"distil: --epochs {cfg.epochs} must be >= 1, --lr {cfg.lr} and --lr-final "
            f"{cfg.lr_final} in (0, 1]"
        )
    episodes = cfg.rounds * (cfg.episodes_per_round + cfg.starts_per_round)
    check_seed(cfg.seed, "--seed", last=cfg.seed + episodes - 1)
    if not scenarios:
        raise ConfigError("distil: give at least one --scenario")
    if checkpoint is not None:
        source, what = resolve_checkpoint(checkpoint), "the checkpoint"
    else:
        assert agent is not None  # one of the two, checked above
        source, what = resolve_agent(agent), "the agent file"
    scenarios = [resolve_scenario(sc) for sc in scenarios]
    rounds_csv = output_files.distil_rounds(out)
    if out.resolve() == Path(source).resolve():
        raise ConfigError(f"distil: --out {out} would overwrite {what} it starts from")
    if rounds_csv.resolve() in (out.resolve(), Path(source).resolve()):
        raise ConfigError(
            f"distil: --out {out}: its rounds go to {rounds_csv}, which would overwrite "
            f"{'it' if rounds_csv.resolve() == out.resolve() else what}; "
            "name the output F.pt"
        )
    output_files.check_output_file(out, "--out")
    output_files.check_output_file(rounds_csv, "--out")
    if checkpoint is not None:
        ckpt = read_checkpoint(source)
    else:
        fresh = load_agent(source)
        if fresh.obs_normalization:
            raise ConfigError(
                f"distil: --agent {source}: obs_normalization is not supported from fresh "
                "networks (the student's statistics would stay empty); start from a checkpoint"
            )
        ckpt = fresh_checkpoint(fresh, fresh.observation.size, 2, cfg.seed)  # actions (a_x, a_y)
    loaded = [m for sc in scenarios for m in as_set(load_scenario_or_set(sc)).members]
    highways = [sc.source or sc.name for sc in loaded if not sc.circuit]
    if cfg.teacher == "racing-line" and highways:
        raise ConfigError(
            f"distil: --teacher racing-line needs circuit scenarios (circuit: true), "
            f"{highways[0]} is not one: the line crosses both lanes of a highway"
        )
    if cfg.mirror and highways:
        raise ConfigError(
            f"distil: --mirror needs circuit scenarios (circuit: true), {highways[0]} is not "
            "one: a highway's mirror image swaps its traveling and passing lanes"
        )
    with one_torch_thread():  # one core per process, as the workers; faster for one sample
        reports, student = _distil(ckpt, loaded, cfg, on_round)
    payload = dict(ckpt.payload)
    payload["actor"] = {k: v.detach().clone() for k, v in student.state_dict().items()}
    payload["distilled"] = {
        "from": str(source),  # the checkpoint, or the agent file of fresh networks
        "from_sha256": hashlib.sha256(Path(source).read_bytes()).hexdigest(),
        "scenarios": [str(Path(sc).resolve()) for sc in scenarios],
        "config": asdict(cfg),
        "rounds": [asdict(rep) for rep in reports],
    }
    with atomic_open(out) as f:
        seal(payload)  # the new actor's digest
        torch.save(payload, f)
    table = pd.DataFrame([asdict(rep) for rep in reports])
    atomic_write_text(rounds_csv, table.to_csv(index=False))
    return reports


def _distil(
    ckpt: Checkpoint,
    scenarios: list[Scenario],
    cfg: DistilConfig,
    on_round: Callable[[RoundReport], None] | None,
) -> tuple[list[RoundReport], Actor]:
    teacher, _ = build_models(ckpt.obs_size, ckpt.action_size, ckpt.agent)
    teacher.load_state_dict(ckpt.payload["actor"])
    teacher.eval()
    student = copy.deepcopy(teacher)
    guard = CutInGuard(gate_s=cfg.gate_s, anticipate_mps2=cfg.anticipate_mps2)
    sight = teacher_preview_m(ckpt.agent)
    rules: dict[str, Callable[[], CruiseDriver | CurveSpeedDriver]] = {
        "cruise": CruiseDriver,
        "curve-speed": lambda: CurveSpeedDriver(
            lateral=TEACHER_LATERAL, braking=TEACHER_BRAKING, preview_m=sight
        ),
        "racing-line": lambda: CurveSpeedDriver(
            lateral=TEACHER_LATERAL,
            braking=TEACHER_BRAKING,
            preview_m=sight,
            line_p=cfg.line_band,
        ),
    }
    driver = rules[cfg.teacher]() if cfg.teacher in rules else None

    def label(obs: np.ndarray, env: HighwayCruiseEnv) -> Label:
        """The teacher's action for this state, the sample's loss weights and the copies
        of the observation that take the same label."""
        if driver is not None:
            action = driver.act(env)
            braking = max(0.0, -float(action[0]))
            beside = cfg.alongside_weight > 0 and car_in_other_lane(env, ALONGSIDE_M)
            weights = (1.0 + cfg.brake_weight * braking, 1.0 + cfg.alongside_weight * beside)
            return action, weights, _copies(obs, env, driver, cfg.ignored_car_copies, rng)
        with torch.no_grad():
            wanted = teacher(torch.as_tensor(obs, dtype=torch.float32))[0].numpy()
        before = guard.overrides
        action = guard.filter(np.clip(wanted, -1.0, 1.0), env)
        weight = cfg.override_weight if guard.overrides > before else 1.0
        return action, (weight, weight), []

    rng = np.random.default_rng(cfg.seed)
    fitted = [*student.trunk.parameters(), *student.mean_head.parameters()]
    opt = torch.optim.Adam(fitted, lr=cfg.lr)
    data = _Data([], [], [])
    n, starts_seed = len(scenarios), cfg.seed + cfg.rounds * cfg.episodes_per_round
    lanes = ckpt.agent.lane_neighbours  # the observations hold the lane block
    reports = []
    for r in range(cfg.rounds):
        overrides = guard.overrides
        teacher_drives = driver is not None and r == 0
        ends = {"collision": 0, "offroad": 0}
        gaps: list[float] = []
        batches = (  # (episode length, the round's first seed, count)
            (cfg.length_s, cfg.seed + r * cfg.episodes_per_round, cfg.episodes_per_round),
            (cfg.start_length_s, starts_seed + r * cfg.starts_per_round, cfg.starts_per_round),
        )
        for j, scenario in enumerate(scenarios):
            for length_s, first_seed, count in batches:
                seeds = range(first_seed + j, first_seed + count, n)  # k-th: scenario k % n
                if not seeds:
                    continue
                driven = scenario.with_random_start() if cfg.random_start else scenario
                env = policy_env(ckpt, driven.with_length(length_s))
                try:
                    for seed in seeds:
                        end = _drive(
                            env, seed, student, label, teacher_drives, data, gaps, cfg, rng
                        )
                        if end is not None:
                            ends[end] += 1
                finally:
                    env.close()
        for group in opt.param_groups:
            group["lr"] = _round_lr(cfg, r)
        loss = _fit(student, data.obs, data.labels, data.weights, opt, cfg, rng, lanes)
        steps = len(gaps)  # one per step; the data also hold the copies
        share = (guard.overrides - overrides) / steps
        disagreement = float(np.mean(gaps))
        report = RoundReport(
            r, steps, share, ends["collision"], ends["offroad"], loss, disagreement
        )
        reports.append(report)
        if on_round is not None:
            on_round(report)
    return reports, student


def car_in_other_lane(env: HighwayCruiseEnv, reach_m: float) -> bool:
    """Whether an observed car of the lane the ego is not in is within ``reach_m`` ahead
    or behind (centre to centre)."""
    near = env.surroundings
    if near is None:
        return False
    g, st = env.geometry, env.ego.state
    lane = 0 if g.lane_offset(g.project(st.x, st.y).d) < 0 else 1  # as the cruise rule's
    return any(
        car_lane != lane and abs(x) < reach_m
        for (x, _), car_lane in zip(near.xy, near.lanes, strict=False)
    )


def _round_lr(cfg: DistilConfig, r: int) -> float:
    """Adam's step in round ``r``: from ``lr`` to ``lr_final`` geometrically."""
    if cfg.lr_final is None or cfg.rounds == 1:
        return cfg.lr
    return cfg.lr * (cfg.lr_final / cfg.lr) ** (r / (cfg.rounds - 1))


Weights = tuple[float, float]
"""A sample's loss weights: its longitudinal and its lateral error's."""
Label = tuple[np.ndarray, Weights, list[np.ndarray]]
"""A state's label: the teacher's action, the loss weights, more observations it labels."""
Labeller = Callable[[np.ndarray, HighwayCruiseEnv], Label]
"""``label(obs, env) -> Label`` for the state the env is in."""
IGNORED_SHIFT_M = 60.0
"""How far :func:`ignored_cars_moved` moves a car, at most, either way [m]."""
IGNORED_REL_SPEED = 5.0
"""How much :func:`ignored_cars_moved` changes a car's speed, at most, either way [m/s]."""


def ignored_cars_moved(near: Surroundings, half: float, rng: np.random.Generator) -> Surroundings:
    """``near`` with each car of the passing lane (lane 1) and each behind the ego in the
    traveling lane gone at even odds, or else moved along the road by up to
    :data:`IGNORED_SHIFT_M` and its speed changed by up to :data:`IGNORED_REL_SPEED` (a car
    behind stays behind, ``half``: the ego's and a car's half lengths [m]); the traveling
    lane's cars ahead kept as they are."""
    keep, xy, rel = [], near.xy.copy(), near.rel_speed.copy()
    for i, lane in enumerate(near.lanes):
        if lane == 0 and xy[i, 0] > 0:
            keep.append(i)
        elif rng.random() < 0.5:
            keep.append(i)
            xy[i, 0] += rng.uniform(-IGNORED_SHIFT_M, IGNORED_SHIFT_M)
            if lane == 0:
                xy[i, 0] = min(xy[i, 0], -half - 1.0)
            rel[i] += rng.uniform(-IGNORED_REL_SPEED, IGNORED_REL_SPEED)
    return Surroundings(
        tuple(near.ids[i] for i in keep),
        xy[keep].reshape(-1, 2),
        rel[keep],
        tuple(near.lanes[i] for i in keep),
        near.leader_gap_m,
    )


def _keeps_the_leader(before: Surroundings, after: Surroundings) -> bool:
    """Whether ``after``'s nearest ``N_CARS`` (what the observation holds) still hold
    ``before``'s leader, the traveling lane's nearest car ahead (if any)."""
    ahead = [i for i, lane in enumerate(before.lanes) if lane == 0 and before.xy[i, 0] > 0]
    if not ahead:
        return True
    leader = before.ids[min(ahead, key=lambda i: before.xy[i, 0])]
    dist = np.hypot(after.xy[:, 0], after.xy[:, 1])
    k = after.ids.index(leader)
    return int((dist < dist[k]).sum()) < N_CARS


def _copies(
    obs: np.ndarray,
    env: HighwayCruiseEnv,
    driver: CruiseDriver | CurveSpeedDriver,
    count: int,
    rng: np.random.Generator,
) -> list[np.ndarray]:
    """Up to ``count`` observations of this state with the cars the rule's last action
    ignored moved or gone (:func:`ignored_cars_moved`; none where it looked at them, and
    none that would push its leader out of the observed ``N_CARS``)."""
    near = env.surroundings
    if not count or near is None:
        return []
    if not (isinstance(driver, CruiseDriver) and driver.sees_only_its_leader(env)):
        return []
    half = (env.params.length + CAR_LENGTH_M) / 2
    lane_block = env.observation_settings.lane_neighbours
    lefthand = env.geometry.lefthand
    moved = [ignored_cars_moved(near, half, rng) for _ in range(count)]
    return [
        with_cars(obs, other, lefthand, lane_block, half)
        for other in moved
        if _keeps_the_leader(near, other)
    ]


@dataclass
class _Data:
    """The aggregated observations, their labels and loss weights."""

    obs: list[np.ndarray]
    labels: list[np.ndarray]
    weights: list[Weights]


def _drive(
    env: HighwayCruiseEnv,
    seed: int,
    student: Actor,
    label: Labeller,
    teacher_drives: bool,
    data: _Data,
    gaps: list[float],
    cfg: DistilConfig,
    rng: np.random.Generator,
) -> str | None:
    """One episode driven by the student (or the teacher), every state labelled and its
    gap to the student's mean action appended to ``gaps``; how it ended, if early."""
    obs, _ = env.reset(seed=seed)
    while True:
        x = torch.as_tensor(obs, dtype=torch.float32)
        with torch.no_grad():
            own = student(x)[0].numpy()
        wanted, weight, copies = label(obs, env)
        share = 1.0 / (1 + len(copies))  # the state's weight, shared out over its copies
        for sample in (obs, *copies):
            data.labels.append(wanted)
            data.obs.append(sample)
            data.weights.append((weight[0] * share, weight[1] * share))
        gaps.append(float(np.abs(wanted - own).sum()))
        driven = wanted if teacher_drives else own
        noisy = driven + cfg.action_noise * rng.standard_normal(own.shape)
        obs, _, terminated, truncated, info = env.step(np.clip(noisy, -1.0, 1.0))
        if terminated or truncated:
            if info["collision"]:
                return "collision"
            return "offroad" if info["offroad"] else None


def _fit(
    student: Actor,
    obs: list[np.ndarray],
    labels: list[np.ndarray],
    weights: Sequence[Weights | float],
    opt: torch.optim.Optimizer,
    cfg: DistilConfig,
    rng: np.random.Generator,
    lane_neighbours: bool = False,
) -> float:
    """Weighted MSE (or L1, ``cfg.loss``) of the student's mean on all data, each axis's
    error averaged with its own weights (a sample's one weight: both axes'); returns the
    last epoch's loss (``lane_neighbours``: the observations hold the lane block)."""
    x_np, y_np = np.asarray(obs), np.asarray(labels)
    w_np = np.asarray(weights, dtype=np.float32)
    w_np = np.repeat(w_np[:, None], 2, axis=1) if w_np.ndim == 1 else w_np
    if cfg.mirror:  # the same label in the mirror image: a_x kept, the lateral negated
        x_np = np.concatenate([x_np, mirror_observation(x_np, lane_neighbours)])
        y_np = np.concatenate([y_np, y_np * np.array([1.0, -1.0], y_np.dtype)])
        w_np = np.concatenate([w_np, w_np])
    x = torch.as_tensor(x_np, dtype=torch.float32)
    y = torch.as_tensor(y_np, dtype=torch.float32)
    w = torch.as_tensor(w_np, dtype=torch.float32)
    axes = torch.tensor([1.0, cfg.lateral_weight])
    total = 0.0
    for _ in range(cfg.epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        total = 0.0
        for i in range(0, len(x), cfg.batch_size):
            idx = order[i : i + cfg.batch_size]
            mean, _ = student(x[idx])
            error = mean - y[idx]
            error = _error(error, cfg.loss)
            loss = (axes * (w[idx] * error).sum(0) / w[idx].sum(0)).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
    return total / len(x)


def _error(error: torch.Tensor, loss: str) -> torch.Tensor:
    """The loss per element of ``error`` (student - label), :data:`LOSSES`."""
    if loss == "l1":
        return error.abs()
    if loss == "smooth-l1":
        return torch.nn.functional.smooth_l1_loss(
            error, torch.zeros_like(error), reduction="none", beta=SMOOTH_L1_BETA
        )
    return error * error
