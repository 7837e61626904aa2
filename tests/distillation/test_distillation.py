"""Distilling the cut-in guard into an actor: the fit (no SUMO) and one short round."""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from helpers import stand_in_env

from sumo_rl_drive.a3c.checkpoint import (
    Checkpoint,
    fresh_checkpoint,
    load_policy,
    read_checkpoint,
)
from sumo_rl_drive.a3c.config import AgentConfig, load_agent
from sumo_rl_drive.a3c.networks import build_models
from sumo_rl_drive.cli import main
from sumo_rl_drive.distillation import (
    TEACHER_MARGIN_M,
    DistilConfig,
    RoundReport,
    _fit,
    car_in_other_lane,
    distil,
    ignored_cars_moved,
    teacher_preview_m,
)
from sumo_rl_drive.env.observation import LANE_NEIGHBOUR_ITEMS, N_CARS, OBS_SIZE, RAY_RANGE_M
from sumo_rl_drive.errors import CheckpointError
from sumo_rl_drive.output_files import EVALUATION_META
from sumo_rl_drive.policies.trained import policy_env

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "agents" / "highway-a3c.pt"


def _fitted(
    obs: np.ndarray,
    labels: np.ndarray,
    weights: Sequence[float | tuple[float, float]],
    loss: str = "mse",
) -> torch.Tensor:
    """The mean of a small actor fitted to (obs, labels) with ``weights``, on ``obs``."""
    torch.manual_seed(0)
    actor, _ = build_models(obs.shape[1], 2, AgentConfig(hidden_sizes=(32,)))
    opt = torch.optim.Adam(actor.parameters(), lr=1e-2)
    rng = np.random.default_rng(0)
    cfg = DistilConfig(epochs=60, batch_size=16, loss=loss)  # type: ignore[arg-type]
    _fit(actor, list(obs), list(labels), weights, opt, cfg, rng)
    return actor(torch.as_tensor(obs))[0].detach()


def test_the_fit_pulls_the_mean_onto_the_labels() -> None:
    obs = np.random.default_rng(1).standard_normal((64, 4)).astype(np.float32)
    labels = np.where(obs[:, :1] > 0, [[0.5, -0.5]], [[-0.5, 0.5]]).astype(np.float32)
    mean = _fitted(obs, labels, [1.0] * 64)
    assert float(((mean - torch.as_tensor(labels)) ** 2).mean()) < 0.03  # 0.25 at mean 0


def test_overrides_weigh_more_where_labels_disagree() -> None:
    obs = np.zeros((20, 4), np.float32)  # one state, two labels: 10 overrides at weight 10
    labels = np.array([[0.5, 0.5]] * 10 + [[-0.5, -0.5]] * 10, np.float32)
    mean = _fitted(obs, labels, [10.0] * 10 + [1.0] * 10)
    expected = (10 * 0.5 - 0.5) / 11  # the weighted mean, 0.41
    np.testing.assert_allclose(mean.numpy(), expected, atol=0.05)


def test_per_axis_weights_weigh_each_axis_on_its_own() -> None:
    """The brake weight's shape: a heavy longitudinal label pulls a_x, not the lane."""
    obs = np.zeros((20, 4), np.float32)
    labels = np.array([[0.5, 0.5]] * 10 + [[-0.5, -0.5]] * 10, np.float32)
    mean = _fitted(obs, labels, [(10.0, 1.0)] * 10 + [(1.0, 1.0)] * 10)
    np.testing.assert_allclose(mean[:, 0].numpy(), (10 * 0.5 - 0.5) / 11, atol=0.05)
    np.testing.assert_allclose(mean[:, 1].numpy(), 0.0, atol=0.05)


def test_l1_fits_the_labels_median_where_the_choice_is_not_in_the_observation() -> None:
    """One state labelled 'left lane' 15 times and 'right lane' 5 times: the squared
    error fits their mean (the line between the lanes), the absolute one the majority."""
    obs = np.zeros((20, 4), np.float32)
    labels = np.array([[0.0, 0.67]] * 15 + [[0.0, -0.67]] * 5, np.float32)
    np.testing.assert_allclose(_fitted(obs, labels, [1.0] * 20)[:, 1], 0.335, atol=0.05)
    np.testing.assert_allclose(_fitted(obs, labels, [1.0] * 20, "l1")[:, 1], 0.67, atol=0.05)
    smooth = _fitted(obs, labels, [1.0] * 20, "smooth-l1")[:, 1]  # the median, too
    np.testing.assert_allclose(smooth, 0.67, atol=0.05)


@pytest.mark.parametrize(
    ("car", "beside"),
    [
        ((20.0, 1, 25.0), True),  # the other lane, 20 m ahead
        ((-25.0, 1, 35.0), True),  # ... 25 m behind
        ((45.0, 1, 25.0), False),  # ... too far
        ((10.0, 0, 20.0), False),  # its own lane
    ],
)
def test_alongside_means_a_near_car_of_the_other_lane(
    left_geometry: Any, car: tuple[float, int, float], beside: bool
) -> None:
    g = left_geometry
    env = stand_in_env(g, 100.0, g.lane_centre_d(0), 25.0, car)
    assert car_in_other_lane(env, 30.0) is beside


def test_ignored_cars_moved_keeps_the_cars_ahead_in_its_lane_and_moves_or_drops_the_rest(
    left_geometry: Any,
) -> None:
    g = left_geometry
    cars = [(ds, k % 2, 30.0 + k) for k, ds in enumerate(range(-90, 100, 12))]
    near = stand_in_env(g, 100.0, g.lane_centre_d(0), 30.0, *cars).surroundings
    half = 4.9
    rows = zip(near.ids, near.xy, near.lanes, strict=True)
    ahead = {vid for vid, (x, _), lane in rows if lane == 0 and x > 0}
    rng = np.random.default_rng(0)
    counts = []
    for _ in range(20):
        moved = ignored_cars_moved(near, half, rng)
        same = {vid: k for k, vid in enumerate(near.ids)}
        counts.append(len(moved.ids) - len(ahead))
        assert ahead <= set(moved.ids)
        for k, vid in enumerate(moved.ids):
            was = same[vid]
            assert moved.lanes[k] == near.lanes[was] and moved.xy[k, 1] == near.xy[was, 1]
            shift = moved.xy[k, 0] - near.xy[was, 0]
            faster = moved.rel_speed[k] - near.rel_speed[was]
            if vid in ahead:
                assert shift == 0 and faster == 0
            else:
                assert abs(shift) <= 60.0 and abs(faster) <= 5.0
            if moved.lanes[k] == 0 and vid not in ahead:
                assert moved.xy[k, 0] <= -half - 1.0  # behind stays behind
    others = len(near.ids) - len(ahead)
    assert min(counts) < others / 2 < max(counts)  # each gone at even odds


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--rounds", "0"], "--rounds 0"),
        (["--episodes", "-1"], "--episodes -1"),
        (["--starts", "-2"], "--starts -2"),
        (["--length", "0"], "--length 0"),
        (["--brake-weight", "-1"], "--brake-weight -1.0 must be >= 0"),
        (["--alongside-weight", "nan"], "--alongside-weight nan must be >= 0"),
        (["--mirror"], "--mirror needs circuit scenarios"),  # the default highway scenarios
        (["--ignored-car-copies", "-1"], "--ignored-car-copies -1 must be >= 0"),
        (["--ignored-car-copies", "2"], "--ignored-car-copies needs --teacher cruise"),
        (["--teacher", "racing-line"], "racing-line needs circuit scenarios"),
        (["--line-band", "0.3"], "--line-band needs --teacher racing-line"),
        (["--teacher", "racing-line", "--line-band", "1"], "--line-band 1.0 must be in (0, 1)"),
        (["--teacher", "racing-line", "--line-band", "nan"], "--line-band nan must be in"),
    ],
)
def test_bad_counts_stop_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], says: str
) -> None:
    out = tmp_path / "x.pt"
    code = main(["distil", "--checkpoint", str(SHIPPED), "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert code == 2 and says in err and err.count("\n") == 1
    assert not out.exists()


def test_it_will_not_overwrite_its_source(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "policy.pt"
    source.write_bytes(SHIPPED.read_bytes())
    assert main(["distil", "--checkpoint", str(source), "--out", str(source)]) == 2
    assert "would overwrite" in capsys.readouterr().err
    assert source.read_bytes() == SHIPPED.read_bytes()


@pytest.mark.sumo
def test_one_short_round_writes_a_loadable_checkpoint(highway_dict: dict[str, Any],
                                                      tmp_path: Path) -> None:  # fmt: skip
    scenario = tmp_path / "highway.yaml"
    scenario.write_text(yaml.safe_dump(highway_dict), encoding="utf-8")
    digest = hashlib.sha256(SHIPPED.read_bytes()).hexdigest()
    out = tmp_path / "distilled.pt"
    right = ROOT / "routes" / "highway-righthand.yaml"
    cfg = DistilConfig(
        rounds=1, episodes_per_round=2, starts_per_round=2, start_length_s=1.0, epochs=1,
        length_s=5.0,
    )  # fmt: skip
    reports = distil(SHIPPED, [scenario, right], out, cfg)  # 5 s and 1 s on each
    assert hashlib.sha256(SHIPPED.read_bytes()).hexdigest() == digest  # source untouched
    assert len(reports) == 1 and reports[0].steps == 2 * 50 + 2 * 10  # all four to the end
    policy, _ = load_policy(out)
    assert policy.act(np.zeros(policy.obs_size, np.float32)).shape == (2,)
    ckpt, source = read_checkpoint(out), read_checkpoint(SHIPPED)
    assert ckpt.payload["distilled"]["rounds"][0]["steps"] == reports[0].steps
    assert ckpt.payload["distilled"]["from_sha256"] == digest
    assert ckpt.payload["distilled"]["scenarios"] == [str(scenario), str(right)]
    rounds = pd.read_csv(out.with_suffix(".csv"))
    assert list(rounds["steps"]) == [reports[0].steps]
    for key, value in source.payload["critic"].items():
        assert torch.equal(ckpt.payload["critic"][key], value)


@pytest.mark.sumo
def test_the_cruise_teacher_labels_every_step_and_drives_the_first_round(tmp_path: Path) -> None:
    out = tmp_path / "student.pt"
    cfg = DistilConfig(
        rounds=2, episodes_per_round=1, starts_per_round=0, epochs=1, length_s=5.0,
        teacher="cruise", action_noise=0.0,
    )  # fmt: skip
    seen: list[RoundReport] = []  # each round's report as it ends (the CLI prints them)
    reports = distil(
        SHIPPED, [ROOT / "routes" / "validation" / "v02-sparse-slow.yaml"], out, cfg,
        on_round=seen.append,
    )  # fmt: skip
    assert seen == reports
    assert [r.override_share for r in reports] == [0.0, 0.0]  # no guard involved
    # round 0 is the teacher's own driving: 5 s on the road, whatever the student does
    assert reports[0].steps == 50 and reports[0].collisions == reports[0].offroad == 0
    assert reports[0].disagreement > 0  # the student is today's policy, not the rule
    ckpt = read_checkpoint(out)
    assert ckpt.payload["distilled"]["config"]["teacher"] == "cruise"
    rounds = pd.read_csv(out.with_suffix(".csv"))
    assert list(rounds.columns) == [
        "round", "steps", "override_share", "collisions", "offroad", "loss", "disagreement",
    ]  # fmt: skip


@pytest.mark.sumo
def test_ignored_car_copies_label_the_states_where_the_rule_ignores_that_lane(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sumo_rl_drive.distillation as di

    fitted: list[tuple[np.ndarray, ...]] = []
    fit = di._fit

    def spy(student: Any, obs: Any, labels: Any, weights: Any, *rest: Any) -> float:
        fitted.append((np.asarray(obs), np.asarray(labels), np.asarray(weights)))
        return fit(student, obs, labels, weights, *rest)

    monkeypatch.setattr(di, "_fit", spy)
    agent = ROOT / "agents" / "a3c-highway-lane-choice.yaml"
    cfg = DistilConfig(
        rounds=1, episodes_per_round=1, starts_per_round=0, epochs=1, length_s=10.0,
        teacher="cruise", ignored_car_copies=2,
    )  # fmt: skip
    # an empty traveling lane beside a 12 /km passing lane: blind until it moves over
    scenario = ROOT / "routes" / "validation" / "v13-empty-traveling.yaml"
    (report,) = distil(None, [scenario], tmp_path / "s.pt", cfg, agent=agent)
    obs, labels, weights = fitted[0]
    assert report.steps == 100 and report.collisions == 0  # the copies are not steps
    # each state is followed by its copies: the same label, ego, rays and curvature
    # preview, other cars (slots and the lane block)
    kept = np.r_[0 : OBS_SIZE - 4 * N_CARS, OBS_SIZE : obs.shape[1] - LANE_NEIGHBOUR_ITEMS]
    groups, moved, i = [], 0, 0
    while i < len(obs):
        j = i + 1
        while (
            j < len(obs) and (labels[j] == labels[i]).all() and (obs[j, kept] == obs[i, kept]).all()
        ):
            moved += not np.array_equal(obs[j], obs[i])
            j += 1
        groups.append(j - i)
        # the state's weight shared out: the lateral label's is 1 (no --alongside-weight)
        np.testing.assert_allclose(weights[i:j, 1], 1 / (j - i))
        i = j
    assert len(groups) == report.steps and set(groups) <= {1, 3} and 3 in groups
    assert moved > 0  # the passing lane's cars moved or gone


@pytest.mark.sumo
@pytest.mark.parametrize("teacher", ["curve-speed", "racing-line"])
def test_the_circuit_teachers_drive_a_circuit_from_random_starts(
    tmp_path: Path, teacher: Literal["curve-speed", "racing-line"]
) -> None:
    out = tmp_path / "student.pt"
    cfg = DistilConfig(
        rounds=1, episodes_per_round=2, starts_per_round=0, epochs=1, length_s=8.0,
        teacher=teacher, random_start=True, action_noise=0.0,
    )  # fmt: skip
    agent = ROOT / "agents" / "a3c-circuit.yaml"
    course = ROOT / "routes" / "circuits" / "course-03.yaml"  # as the racing line tests'
    reports = distil(None, [course], out, cfg, agent=agent)  # from fresh networks
    # round 0 is the baseline's own driving: on the track to the end, wherever it started
    assert reports[0].steps == 2 * 80 and reports[0].offroad == reports[0].collisions == 0
    ckpt = read_checkpoint(out)
    config = ckpt.payload["distilled"]["config"]
    assert config["teacher"] == teacher and config["random_start"] is True
    assert ckpt.agent == load_agent(agent) and ckpt.progress.global_step == 0
    assert ckpt.payload["distilled"]["from"] == str(agent)
    env = policy_env(ckpt, course)  # evaluation sees through the agent's ray fan
    try:
        assert env.observation_settings.ray_angles_deg == load_agent(agent).ray_angles_deg
        assert env.observation_settings.ray_angles_deg is not None
    finally:
        env.close()
    fresh = fresh_checkpoint(ckpt.agent, ckpt.obs_size, ckpt.action_size, cfg.seed)
    for key, value in fresh.payload["critic"].items():  # only the actor was fitted
        assert torch.equal(ckpt.payload["critic"][key], value)
    assert any(
        not torch.equal(ckpt.payload["actor"][k], v) for k, v in fresh.payload["actor"].items()
    )


@pytest.mark.sumo
def test_the_racing_line_teacher_drives_within_its_band(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sumo_rl_drive.policies.curve_speed as curve_speed

    bands: list[float] = []

    def recorded(g: Any, max_offset: float) -> Any:
        bands.append(max_offset / g.half_width)
        return line_of(g, max_offset)

    line_of = curve_speed.racing_line
    monkeypatch.setattr(curve_speed, "racing_line", recorded)
    cfg = DistilConfig(
        rounds=1, episodes_per_round=1, starts_per_round=0, epochs=1, length_s=3.0,
        teacher="racing-line", line_band=0.25, random_start=True,
    )  # fmt: skip
    course = ROOT / "routes" / "circuits" / "course-03.yaml"
    out = tmp_path / "student.pt"
    distil(None, [course], out, cfg, agent=ROOT / "agents" / "a3c-circuit.yaml")
    assert bands and all(b == pytest.approx(0.25) for b in bands)
    assert read_checkpoint(out).payload["distilled"]["config"]["line_band"] == 0.25


def test_the_teacher_plans_as_far_as_the_student_sees() -> None:
    assert teacher_preview_m(AgentConfig()) == RAY_RANGE_M - TEACHER_MARGIN_M
    preview = AgentConfig(curvature_preview_m=(0.0, 50.0, 300.0))
    assert teacher_preview_m(preview) == 300.0 - TEACHER_MARGIN_M
    near = AgentConfig(curvature_preview_m=(0.0, 50.0))  # the rays see further
    assert teacher_preview_m(near) == RAY_RANGE_M - TEACHER_MARGIN_M


def _distilled_and_evaluated(
    tmp_path: Path,
    agent: Path,
    scenario: Path,
    teacher: Literal["cruise", "curve-speed"],
    random_start: bool = False,
) -> tuple[Checkpoint, dict[str, Any]]:
    """A one-round student of ``agent``'s fresh networks and the evaluation.yaml of a 3 s
    evaluation of it on ``scenario``."""
    out = tmp_path / "student.pt"
    cfg = DistilConfig(
        rounds=1, episodes_per_round=1, starts_per_round=0, epochs=1, length_s=5.0,
        teacher=teacher, random_start=random_start,
    )  # fmt: skip
    distil(None, [scenario], out, cfg, agent=agent)
    rc = main(["evaluate", "--policy", "a3c", "--checkpoint", str(out), "--scenario",
               str(scenario), "--episodes", "1", "--length-s", "3",
               "--out", str(tmp_path / "ev")])  # fmt: skip
    assert rc == 0
    meta = yaml.safe_load((tmp_path / "ev" / EVALUATION_META).read_text(encoding="utf-8"))
    return read_checkpoint(out), meta


@pytest.mark.sumo
def test_a_student_with_the_curvature_preview_is_evaluated_with_it(tmp_path: Path) -> None:
    agent = ROOT / "agents" / "a3c-circuit-preview.yaml"
    course = ROOT / "routes" / "circuits" / "course-03.yaml"
    ckpt, meta = _distilled_and_evaluated(tmp_path, agent, course, "curve-speed", True)
    edges = load_agent(agent).curvature_preview_m
    assert edges is not None
    assert ckpt.obs_size == OBS_SIZE + len(edges) - 1
    assert meta["curvature_preview_m"] == list(edges) and meta["lane_neighbours"] is False
    # a checkpoint whose networks take the 54 items alone does not fit the preview's env
    plain = fresh_checkpoint(load_agent(ROOT / "agents" / "a3c-circuit.yaml"), OBS_SIZE, 2, 0)
    with pytest.raises(CheckpointError, match=r"obs/action sizes 54/2, the env has \(68,\)"):
        policy_env(dataclasses.replace(plain, agent=ckpt.agent), course)


@pytest.mark.sumo
def test_a_student_with_the_lane_block_is_evaluated_with_it(tmp_path: Path) -> None:
    from sumo_rl_drive.env.observation import LANE_NEIGHBOUR_ITEMS

    agent = ROOT / "agents" / "a3c-highway-lane-block.yaml"
    scenario = ROOT / "routes" / "validation" / "v14-middle.yaml"
    ckpt, meta = _distilled_and_evaluated(tmp_path, agent, scenario, "cruise")
    edges = load_agent(agent).curvature_preview_m
    assert edges is not None and ckpt.agent.lane_neighbours
    assert ckpt.obs_size == OBS_SIZE + len(edges) - 1 + LANE_NEIGHBOUR_ITEMS
    assert meta["lane_neighbours"] is True and meta["curvature_preview_m"] == list(edges)


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--agent", "a3c-circuit"], "needs a rule teacher"),  # the guard's teacher
        (["--agent", "a3c-circuit", "--teacher", "cruise", "--checkpoint", str(SHIPPED)],
         "not allowed with argument"),
    ],
)  # fmt: skip
def test_an_agent_file_needs_a_rule_teacher_and_no_checkpoint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], says: str
) -> None:
    out = tmp_path / "x.pt"
    try:
        code = main(["distil", "--out", str(out), *extra])
    except SystemExit as exc:  # argparse's own refusal
        code = int(exc.code or 0)
    assert code == 2 and says in capsys.readouterr().err
    assert not out.exists()


def test_an_agent_with_observation_statistics_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    agent = tmp_path / "agent.yaml"
    agent.write_text("obs_normalization: true\n", encoding="utf-8")
    out = tmp_path / "x.pt"
    code = main(["distil", "--agent", str(agent), "--teacher", "cruise", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "obs_normalization" in err and err.count("\n") == 1
    assert not out.exists()


def test_mirror_fits_each_label_also_in_the_mirror_image() -> None:
    from sumo_rl_drive.env.observation import OBS_SIZE, mirror_observation

    obs = np.zeros((1, OBS_SIZE), np.float32)
    obs[0, 0], obs[0, 4], obs[0, 13] = 0.5, 0.2, 1.0  # heading left, the rays unlike
    torch.manual_seed(0)
    actor, _ = build_models(OBS_SIZE, 2, AgentConfig(hidden_sizes=(32,)))
    opt = torch.optim.Adam(actor.parameters(), lr=1e-2)
    cfg = DistilConfig(epochs=300, batch_size=16, mirror=True)
    _fit(
        actor,
        list(obs),
        [np.array([0.5, 0.4], np.float32)],
        [1.0],
        opt,
        cfg,
        np.random.default_rng(0),
    )
    mirrored = torch.as_tensor(mirror_observation(obs))
    np.testing.assert_allclose(actor(mirrored)[0].detach().numpy(), [[0.5, -0.4]], atol=0.02)
    np.testing.assert_allclose(
        actor(torch.as_tensor(obs))[0].detach().numpy(), [[0.5, 0.4]], atol=0.02
    )


def test_the_step_falls_geometrically_over_the_rounds() -> None:
    from sumo_rl_drive.distillation import _round_lr

    cfg = DistilConfig(rounds=5, lr=1e-3, lr_final=1e-5)
    assert [_round_lr(cfg, r) for r in range(5)] == pytest.approx(
        [1e-3, 10**-3.5, 1e-4, 10**-4.5, 1e-5]
    )
    assert _round_lr(DistilConfig(rounds=5, lr=1e-3), 4) == 1e-3  # no lr_final: constant
