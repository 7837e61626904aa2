"""HighwayCruise-v0 on a real SUMO: the Gymnasium contract, determinism, and the episode
ends (collision, leaving the road, time limit).

libsumo runs one simulation per process: every test closes its env (the ``make`` fixture
closes the previous one before it makes the next); rollouts of a second instance run in a
subprocess.
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from helpers import LEFT_NET, RIGHT_NET, ROOT

from sumo_rl_drive import ENV_ID
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.env.settings import LANE_CHOICE_BAND, ObservationSettings
from sumo_rl_drive.scenario import Scenario, load_scenario, scenario_from_dict

pytestmark = pytest.mark.sumo

HERE = Path(__file__).resolve().parent
INFO_KEYS = (
    "speed_kmh",
    "lane_offset",
    "lane_index",
    "collision",
    "offroad",
    "sim_time_s",
    "items",
    "evaluation",
)


@pytest.fixture
def make():
    """``make(scenario, **kwargs)``: a fresh env; the previous one is closed first."""
    envs: list[gymnasium.Env] = []

    def _make(scenario: Any = None, **kwargs: Any) -> gymnasium.Env:
        for e in envs:
            e.close()
        scenario = str(ROOT / "routes" / "highway.yaml") if scenario is None else scenario
        env = gymnasium.make(ENV_ID, scenario=scenario, **kwargs)
        envs.append(env)
        return env

    yield _make
    for e in envs:
        e.close()


def fixed_start(
    *,
    lane: str = "traveling",
    position_m: float = 60.0,
    speed_kmh: float = 100.0,
    traveling: float = 0.0,
    passing: float = 0.0,
    length_s: float = 200.0,
    net: Path = LEFT_NET,
) -> Scenario:
    """A scenario with the ego's start fixed (the south straight runs from s = 0 to 256 m)
    and a fixed density per lane [cars/km]."""
    raw = {
        "name": "fixed",
        "network": {"file": str(net), "driving_side": "left" if net == LEFT_NET else "right"},
        "traffic": {
            "traveling": {"speed_kmh": 90, "density_per_km": traveling},
            "passing": {"speed_kmh": 130, "density_per_km": passing},
        },
        "ego": {"start": {"lane": lane, "position_m": position_m, "speed_kmh": speed_kmh}},
        "episode": {"length_s": length_s, "step_length_s": 0.1},
        "reward": "highway-paper",
    }
    return scenario_from_dict(raw, source=ROOT / "routes" / "test-fixed.yaml")


def rollout(scenario: str, seed: int, n: int = 200, reset_every: int = 70) -> list[Any]:
    """Observations, rewards, flags and infos of ``n`` steps of fixed random actions,
    resetting (without a seed) at every episode end and every ``reset_every`` steps."""
    actions = np.random.default_rng(7).uniform(-1, 1, size=(n, 2)) * np.array([1.0, 0.15])
    env = gymnasium.make(ENV_ID, scenario=scenario)
    try:
        obs, info = env.reset(seed=seed)
        out: list[Any] = [("reset", obs.tolist(), info)]
        for k in range(n):
            obs, r, term, trunc, info = env.step(actions[k].astype(np.float32))
            out.append(("step", obs.tolist(), r, term, trunc, info))
            if term or trunc or (k + 1) % reset_every == 0:
                obs, info = env.reset()
                out.append(("reset", obs.tolist(), info))
    finally:
        env.close()
    return out


def lane_keeping(env: HighwayCruiseEnv, lane: int = 0) -> np.ndarray:
    """A P-controller on the offset from a lane centre and the heading error."""
    g, st = env.geometry, env.ego.state
    p = g.project(st.x, st.y)
    err = p.d - g.lane_centre_d(lane)
    heading_err = (st.yaw - p.road_heading + math.pi) % (2 * math.pi) - math.pi
    a_y = st.speed**2 * g.curvature(p.s + 5.0) - 0.8 * err - 2.0 * st.speed * heading_err
    return np.clip(np.array([0.0, a_y]) / env.action_scale, -1, 1).astype(np.float32)


# ---------------------------------------------------------------------------- making


def test_make_with_a_path_and_with_a_scenario(make, monkeypatch):
    monkeypatch.chdir(ROOT)
    env = make("routes/highway.yaml")
    assert isinstance(env.unwrapped, HighwayCruiseEnv)
    assert env.action_space.shape == (2,) and env.observation_space.shape == (54,)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    sc = load_scenario(ROOT / "routes" / "highway-sparse.yaml")
    env = make(sc)
    assert env.unwrapped.scenario is sc
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["sim_time_s"] == 0.0


@pytest.mark.parametrize("preview", [None, (0.0, 20.0, 100.0, 300.0)])
def test_check_env_passes_without_warnings(make, preview):
    from gymnasium.utils.env_checker import check_env

    env = make(observation=ObservationSettings(curvature_preview_m=preview))  # 3 windows
    assert env.observation_space.shape == (54 + (0 if preview is None else 3),)
    try:
        from sumo_rl_drive.env.render import draw_frame  # noqa: F401

        kwargs: dict[str, Any] = {}
    except ImportError:
        kwargs = {"skip_render_check": True}  # render.py not written yet
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, **kwargs)
    assert [str(w.message) for w in caught] == []


def test_info_contents(make):
    env = make()
    obs, info = env.reset(seed=1)
    assert info["sim_time_s"] == 0.0
    for k in range(1, 31):
        obs, reward, term, trunc, info = env.step(lane_keeping(env.unwrapped))
        assert not (term or trunc)
        assert set(INFO_KEYS) <= set(info)
        assert info["sim_time_s"] == pytest.approx(0.1 * k)
        assert info["lane_index"] in (0, 1) and info["collision"] is False
        assert info["offroad"] is False
        assert -1.0 <= info["lane_offset"] <= 1.0
        assert info["evaluation"] and all(0.0 <= e <= 1.0 for e in info["evaluation"].values())
        assert reward == pytest.approx(math.prod(info["evaluation"].values()))
        assert info["items"]["speed_kmh"] == pytest.approx(info["speed_kmh"])
        assert json.dumps(info)  # plain Python values only (CSV writers, subprocesses)
    assert info["lane_index"] == 0 and info["lane_offset"] == pytest.approx(-0.5, abs=0.1)


# ---------------------------------------------------------------------------- determinism


def test_same_seed_same_rollout_in_one_process():
    scenario = str(ROOT / "routes" / "highway.yaml")
    first = rollout(scenario, seed=5)
    second = rollout(scenario, seed=5)
    assert sum(1 for e in first if e[0] == "reset") >= 3  # several resets on the way
    assert first == second
    other = rollout(scenario, seed=6, n=20)
    assert other[0] != first[0]  # another seed: another episode


def test_reseeding_a_running_env_repeats_the_rollout(make):
    """reset(seed=s) after other episodes gives the same episode as a fresh env."""
    env = make()
    obs_a, info_a = env.reset(seed=11)
    steps_a = [env.step(np.array([0.3, 0.0], np.float32)) for _ in range(30)]
    env.reset()
    env.step(np.array([1.0, 0.0], np.float32))
    obs_b, info_b = env.reset(seed=11)
    steps_b = [env.step(np.array([0.3, 0.0], np.float32)) for _ in range(30)]
    np.testing.assert_array_equal(obs_a, obs_b)
    assert info_a == info_b
    for a, b in zip(steps_a, steps_b, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]


def test_same_seed_same_rollout_in_another_process(tmp_path):
    scenario = str(ROOT / "routes" / "highway.yaml")
    code = textwrap.dedent(
        f"""
        import pickle, sys
        sys.path[:0] = [{str(HERE)!r}, {str(HERE.parent)!r}]
        from test_highway_env import rollout
        sys.stdout.buffer.write(pickle.dumps(rollout({scenario!r}, seed=5, n=120)))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        timeout=120,
        cwd=ROOT,
        env={**os.environ, "TMPDIR": str(tmp_path)},
    )
    assert proc.returncode == 0, proc.stderr.decode()
    theirs = pickle.loads(proc.stdout)
    ours = rollout(scenario, seed=5, n=120)
    assert ours == theirs


# ---------------------------------------------------------------------------- episode ends


def test_collision_with_a_slower_car_ahead(make):
    """Traveling lane at 30 cars/km (spacing 1770/53 = 33.4 m): the 90 km/h car ahead of
    the ego's centre is placed 16.7 m away, a bumper gap of 11.8 m, and has moved on
    2.5 m in the SUMO step of the reset. At 130 km/h and full throttle the ego closes
    11 m/s and hits it within about 1.3 s."""
    env = make(fixed_start(speed_kmh=130.0, traveling=30.0))
    obs, info = env.reset(seed=0)
    spacing = env.unwrapped.geometry.length / 53
    assert info["leader_gap_m"] == pytest.approx(spacing / 2 - 4.9 + 2.5, abs=0.1)
    gamma = env.unwrapped.reward_spec.gamma
    for _ in range(40):
        obs, reward, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if term:
            break
    assert term and not trunc, info
    assert info["collision"] is True and info["offroad"] is False
    assert 6 <= env.unwrapped.episode_steps <= 20  # 14.3 m at >= 11 m/s closing speed
    assert reward == pytest.approx(info["reward_tmp"] / (1 - gamma))
    assert reward != pytest.approx(info["reward_tmp"])  # the terminal rule applied
    assert info["reward_tmp"] == pytest.approx(math.prod(info["evaluation"].values()))


def test_leaving_the_road(make):
    """Full lateral action to the left on the south straight: the traveling lane is the
    left one, so the left edge is 1.75 - 0.9 = 0.85 m from the ego's side."""
    env = make(fixed_start())
    env.reset(seed=0)
    offsets = []
    while len(offsets) < 50:
        obs, reward, term, trunc, info = env.step(np.array([0.0, 1.0], np.float32))
        offsets.append(info["lane_offset"])
        if term:
            break
    assert term and not trunc
    assert info["offroad"] is True and info["collision"] is False
    assert len(offsets) < 30
    assert offsets[-1] < -0.5
    assert all(b <= a + 1e-9 for a, b in zip(offsets, offsets[1:], strict=False))
    assert reward == pytest.approx(info["reward_tmp"] / (1 - env.unwrapped.reward_spec.gamma))


def test_truncation_at_the_episode_length(make):
    """2 s (20 steps) straight ahead on the south straight, no traffic: truncated, not
    terminated, on the 20th step, with 2.0 s of simulated time."""
    env = make(fixed_start(length_s=2.0))
    assert env.unwrapped.max_steps == 20
    env.reset(seed=0)
    for k in range(1, 21):
        obs, reward, term, trunc, info = env.step(np.zeros(2, np.float32))
        assert not term
        assert trunc is (k == 20)
    assert info["sim_time_s"] == pytest.approx(2.0)
    assert reward == pytest.approx(info["reward_tmp"])  # no terminal rule on truncation


def test_truncation_after_a_long_lane_keeping_run(make):
    """Around the curves for 60 s with the P-controller; traffic present."""
    sc = fixed_start(length_s=60.0, speed_kmh=90.0, traveling=8.0, passing=4.0)
    env = make(sc)
    obs, info = env.reset(seed=0)
    g, s, travelled = env.unwrapped.geometry, info["ring_s"], 0.0
    for _ in range(600):
        obs, reward, term, trunc, info = env.step(lane_keeping(env.unwrapped))
        assert not term, info
        assert abs(info["lane_offset"] + 0.5) < 0.25  # kept in the traveling lane
        travelled += g.ring_delta(s, info["ring_s"])
        s = info["ring_s"]
        if trunc:
            break
    assert trunc and env.unwrapped.episode_steps == 600
    assert info["sim_time_s"] == pytest.approx(60.0)
    assert travelled > 60.0 + 256.0 + 628.0  # past the east curve, at >= 80 km/h


# ---------------------------------------------------------------------------- actions


@pytest.mark.parametrize("frame", ["vehicle", "road"])
def test_action_frame_on_the_east_curve(make, frame):
    """Zero action from 56 m before the east curve at 100 km/h, for 8 s: in the car's
    frame it drives straight on and leaves the road in the curve; in the road's frame
    the env adds v²/R to a_y and the car follows the curve."""
    env = make(fixed_start(position_m=200.0), action_frame=frame)
    env.reset(seed=0)
    for _ in range(80):
        obs, reward, term, trunc, info = env.step(np.zeros(2, np.float32))
        if term:
            break
    if frame == "vehicle":
        assert term and info["offroad"] and info["accel_y"] == 0.0
    else:
        assert not term, info
        assert 320.0 < info["ring_s"] < 500.0  # well into the curve
        v = info["speed_kmh"] / 3.6
        assert info["accel_y"] == pytest.approx(v * v / 200.0, rel=0.05)


@pytest.mark.parametrize("net", [LEFT_NET, RIGHT_NET], ids=["left", "right"])
def test_lane_frame_holds_a_line_and_changes_lane(make, net):
    """In the lane frame a_y is the track position to hold: held at the traveling lane's
    centre (p = -0.5; p is the paper's track position, ±1 at the edges), at 100 km/h, it
    drives through a 200 m curve and the straight after it within 0.12 m of it; switched
    to the passing lane's centre it moves over, overshooting by less than 0.2 m."""
    # no traffic, 56 m before the east curve
    env = make(fixed_start(position_m=200.0, net=net), action_frame="lane").unwrapped
    env.reset(seed=3)
    reach = 1.0 - env.params.width / (2 * env.geometry.half_width)
    offsets = []
    for k in range(600):
        p_target = -0.5 if k < 300 else 0.5
        _, _, term, trunc, info = env.step(np.array([0.0, p_target / reach], np.float32))
        assert not term, info
        offsets.append(info["lane_offset"])
    p = np.array(offsets) * env.geometry.half_width  # [m] from the road's centre line
    assert np.max(np.abs(p[:300] + 1.75)) < 0.12
    assert p[300:].max() < 1.75 + 0.2
    assert np.max(np.abs(p[400:] - 1.75)) < 0.2


def test_lane_frame_action_for_inverts_the_lane_controller(make):
    """``action_for`` gives the track position whose controller output is the asked
    lateral acceleration (where it is not clipped), and ``lateral_accel_of`` reads it
    back; the cruise rule's lateral action is its target lane's centre."""
    from sumo_rl_drive.policies.cruise import CruiseDriver

    env = make(str(ROOT / "routes" / "highway.yaml"), action_frame="lane").unwrapped
    env.reset(seed=5)
    rule = CruiseDriver()
    reach = 1.0 - env.params.width / (2 * env.geometry.half_width)
    rng = np.random.default_rng(0)
    for _ in range(200):
        a_y = float(rng.uniform(-2.0, 2.0))
        u_x, u_y = env.action_for(1.0, a_y)
        if abs(u_y) < 1.0:
            assert env.lateral_accel_of(np.array([u_x, u_y])) == pytest.approx(a_y, abs=1e-9)
        action = rule.act(env)
        target = rule.target or 0
        assert action[1] == pytest.approx((-0.5 if target == 0 else 0.5) / reach, abs=1e-6)
        _, _, term, trunc, _ = env.step(action)
        assert not (term or trunc)


@pytest.mark.parametrize("net", [LEFT_NET, RIGHT_NET], ids=["left", "right"])
def test_lane_choice_frame_picks_a_lane_and_keeps_it_within_the_band(make, net):
    """In the lane-choice frame a_y picks a lane: started in the passing lane, an action
    inside the band (here wobbling, as a torn policy's would) keeps it on that lane's
    centre through a curve; a clear traveling-lane action moves it over and then the band
    keeps it there, where the lane frame would have driven it onto the lane line."""
    scenario = fixed_start(lane="passing", position_m=200.0, net=net)
    env = make(scenario, action_frame="lane-choice").unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    offsets = []
    for k in range(600):
        wobble = float(rng.uniform(-LANE_CHOICE_BAND, LANE_CHOICE_BAND))
        u_y = -0.6 if 300 <= k < 310 else wobble
        _, _, term, trunc, info = env.step(np.array([0.0, u_y], np.float32))
        assert not term, info
        offsets.append(info["lane_offset"] * env.geometry.half_width)  # [m], + passing side
    d = np.array(offsets)
    assert np.max(np.abs(d[:300] - 1.75)) < 0.12  # the passing lane's centre
    assert np.max(np.abs(d[450:] + 1.75)) < 0.2  # the traveling lane's centre
    # the cruise rule's labels in this frame pick its lane, beyond the band
    g = env.geometry
    assert env.lane_action(g.lane_centre_d(0)) < -LANE_CHOICE_BAND
    assert env.lane_action(0.3 * g.lane_centre_d(1)) > LANE_CHOICE_BAND  # nearer to lane 1


def test_lane_choice_band_is_an_env_setting(make):
    """A lateral action of -0.3, past the default band, moves the ego from the passing
    lane over to the traveling lane; within a band of 0.4 it keeps the passing lane."""

    def offset_after(**kwargs: Any) -> float:
        env = make(fixed_start(lane="passing", position_m=60.0), **kwargs).unwrapped
        env.reset(seed=1)
        for _ in range(100):
            _, _, term, _, info = env.step(np.array([0.0, -0.3], np.float32))
            assert not term
        return float(info["lane_offset"] * env.geometry.half_width)

    assert offset_after(action_frame="lane-choice") < -1.5
    assert offset_after(action_frame="lane-choice", lane_choice_band=0.4) > 1.5
    with pytest.raises(ValueError, match=r"lane_choice_band 1.0: must be in \[0, 1\)"):
        make(action_frame="lane-choice", lane_choice_band=1.0)


def test_lane_choice_frame_starts_each_episode_in_the_ego_s_lane(make):
    """The lane picked last does not carry over into the next episode: a run that ends in
    the traveling lane, then an episode started in the passing lane with a_y = 0, stays
    in the passing lane."""
    env = make(fixed_start(lane="passing", position_m=60.0), action_frame="lane-choice")
    env = env.unwrapped
    env.reset(seed=1)
    for _ in range(100):
        _, _, _, _, info = env.step(np.array([0.0, -1.0], np.float32))
    assert info["lane_offset"] < 0  # over in the traveling lane
    env.reset(seed=2)
    for _ in range(100):
        _, _, term, _, info = env.step(np.zeros(2, np.float32))
        assert not term
    assert info["lane_offset"] * env.geometry.half_width == pytest.approx(1.75, abs=0.12)


def test_the_ray_fan_is_an_env_setting(make):
    """The paper's fan written out gives the default observation to the bit; a fan
    bunched ahead sees farther down the south straight than the paper's ±10° rays."""
    start = fixed_start(position_m=20.0)

    def first_obs(fan: list[float] | None) -> np.ndarray:
        return make(start, observation=ObservationSettings(fan)).reset(seed=0)[0]

    default = first_obs(None)
    np.testing.assert_array_equal(first_obs(list(range(-90, 91, 20))), default)
    ahead = first_obs([-90, -40, -15, -5, -1, 1, 5, 15, 40, 90])
    np.testing.assert_array_equal(ahead[:4], default[:4])
    assert ahead[8] > default[8] and ahead[9] > default[9]  # the two middle rays
    assert ahead[4] == default[4] and ahead[13] == default[13]  # ±90° in both fans
    with pytest.raises(ValueError, match="ray_angles_deg: must be symmetric"):
        make(start, observation=ObservationSettings((-90, -70, -50, -30, -10, 10, 30, 50, 70, 80)))


def test_unknown_action_frame_is_a_value_error(make):
    with pytest.raises(ValueError, match="action_frame"):
        make(action_frame="world")


@pytest.mark.parametrize("bad", [[math.nan, 0.0], [0.0, math.inf], [-math.inf, 1.0]])
def test_non_finite_action_is_a_value_error(make, bad):
    env = make(fixed_start())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.unwrapped.step(np.array(bad))


def test_wrong_action_shape_is_a_value_error(make):
    env = make(fixed_start())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.unwrapped.step(np.zeros(3))


def test_out_of_range_action_is_clipped(make):
    env = make(fixed_start(traveling=10.0, passing=5.0)).unwrapped
    results = []
    for action in ([5.0, -3.0], [1.0, -1.0]):
        env.reset(seed=3)
        results.append([env.step(np.array(action)) for _ in range(5)])
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(*results, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, te1, tr1, i1) == (r2, te2, tr2, i2)
    assert results[0][-1][4]["accel_x"] == pytest.approx(env.action_scale[0])


# ---------------------------------------------------------------------------- render, close


def test_rgb_array_render(make):
    try:
        from sumo_rl_drive.env.render import draw_frame  # noqa: F401
    except ImportError:
        pytest.skip("sumo_rl_drive.env.render.draw_frame does not exist yet")
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 0 and frame.shape[1] > 0
    assert frame.std() > 0  # not a blank image
    env = make()
    env.reset(seed=0)
    assert env.render() is None


def test_bad_render_mode(tmp_path):
    with pytest.raises(ValueError, match="render_mode"):
        HighwayCruiseEnv(ROOT / "routes" / "highway.yaml", render_mode="human")


def test_close_twice_and_step_after_close(make):
    env = make()
    env.reset(seed=0)
    env.close()
    env.close()
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(np.zeros(2, np.float32))
    obs, info = env.reset(seed=0)  # a closed env can start again
    assert info["sim_time_s"] == 0.0
    env.close()
    never_reset = gymnasium.make(ENV_ID, scenario=str(ROOT / "routes" / "highway.yaml"))
    never_reset.close()
    never_reset.close()


def test_a_second_env_in_the_process_takes_over_sumo():
    """libsumo runs one simulation per process: the env that resets last owns it; the
    other must reset (which takes SUMO back) before it steps again."""
    scenario = str(ROOT / "routes" / "highway.yaml")
    first = gymnasium.make(ENV_ID, scenario=scenario)
    second = gymnasium.make(ENV_ID, scenario=scenario)
    try:
        first.reset(seed=0)
        second.reset(seed=0)
        second.step(np.zeros(2, np.float32))
        with pytest.raises(RuntimeError, match="reset"):
            first.unwrapped.step(np.zeros(2, np.float32))
        obs, info = first.reset(seed=0)
        assert info["sim_time_s"] == 0.0
        first.step(np.zeros(2, np.float32))
        assert not second.unwrapped.bridge.running
    finally:
        first.close()
        second.close()


# ---------------------------------------------------------------------------- bad networks


CORRUPT_CHECK = """
import json, sys
from pathlib import Path
from sumo_rl_drive.env.highway import HighwayCruiseEnv
from sumo_rl_drive.errors import SumoRlDriveError
from sumo_rl_drive.scenario import scenario_from_dict
results = {}
for net in sys.argv[2:]:
    raw = json.loads(sys.argv[1])
    raw["network"]["file"] = net
    try:
        env = HighwayCruiseEnv(scenario_from_dict(raw, source=Path(net).with_suffix(".yaml")))
        env.reset(seed=0)
        env.step([0.0, 0.0])
        env.close()
        results[net] = ["ok", ""]
    except SumoRlDriveError as e:
        results[net] = [type(e).__name__, str(e)]
print(json.dumps(results))
"""


def test_corrupt_network_files_give_clear_errors(tmp_path, highway_dict):
    """Each corrupt net gives a ConfigError/SimulationError naming the file; never a hang
    or a crash (SUMO itself segfaults on a ring whose connections are missing)."""
    import re

    text = LEFT_NET.read_text(encoding="utf-8")
    nets = {
        "truncated": text[: len(text) // 2],
        "garbage": "\x00\x01 this is not a network at all",
        "bad-number": text.replace('speed="55.56"', 'speed="fast"', 1),
        "no-connections": re.sub(r"<connection [^>]*/>", "", text),
        "no-edges": '<net version="1.20" lefthand="true"></net>\n',
    }
    paths = []
    for name, content in nets.items():
        path = tmp_path / f"{name}.net.xml"
        path.write_text(content, encoding="utf-8")
        paths.append(str(path))
    raw = copy.deepcopy(highway_dict)
    proc = subprocess.run(
        [sys.executable, "-c", CORRUPT_CHECK, json.dumps(raw), *paths],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env={**os.environ, "TMPDIR": str(tmp_path)},
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads(proc.stdout)
    for path in paths:
        kind, msg = results[path]
        assert kind in ("ConfigError", "SimulationError"), (path, kind, msg)
        assert Path(path).name in msg and "\n" not in msg, msg
    assert "closed ring" in results[str(tmp_path / "no-connections.net.xml")][1]
    assert "not a SUMO network" in results[str(tmp_path / "garbage.net.xml")][1]


@pytest.mark.parametrize("route", ["highway.yaml", "highway-righthand.yaml"])
def test_a_positive_lateral_action_steers_toward_the_traveling_side(make, route):
    """The lateral action is the driving side's (mirrored in right-hand traffic), so the
    same action means the same manoeuvre on both sides."""
    env = make(str(ROOT / "routes" / route), action_frame="road")
    moved = {}
    for u_y in (0.2, -0.2):  # 1.2 m/s² for 0.8 s: ~0.4 m, within the 0.85 m to the edge
        _, info = env.reset(seed=5)
        p0 = info["lane_offset"]
        for _ in range(8):
            _, _, terminated, _, info = env.step(np.array([0.0, u_y], dtype=np.float32))
            assert not terminated, info
        moved[u_y] = info["lane_offset"] - p0
    assert moved[0.2] < -0.05 and moved[-0.2] > 0.05, moved  # p: -1 at the traveling-side edge


def test_the_lane_block_is_appended_and_sorts_the_observed_cars_by_lane(make):
    """The lane block leaves the paper's 54 items as they are and repeats the observed
    cars' nearest per lane (checked against the env's surroundings)."""
    from sumo_rl_drive.env.observation import LANE_NEIGHBOUR_ITEMS, OBS_SIZE, lane_neighbours
    from sumo_rl_drive.sim.cars import CAR_LENGTH_M

    def drive(observation: ObservationSettings) -> list[tuple[np.ndarray, Any]]:
        dense = str(ROOT / "routes" / "highway-dense.yaml")
        env = make(dense, action_frame="lane", observation=observation)
        seen = [(env.reset(seed=3)[0], env.unwrapped.surroundings)]
        for _ in range(20):  # in the traveling lane
            seen.append((env.step(np.array([0.0, -0.67]))[0], env.unwrapped.surroundings))
        return seen

    plain = drive(ObservationSettings())
    block = drive(ObservationSettings(lane_neighbours=True))
    half = (4.8 + CAR_LENGTH_M) / 2  # the shipped ego's length
    present = 0
    for (obs, _), (with_block, near) in zip(plain, block, strict=True):
        assert with_block.shape == (OBS_SIZE + LANE_NEIGHBOUR_ITEMS,)
        np.testing.assert_array_equal(with_block[:OBS_SIZE], obs)
        xs = near.xy[:, 0].tolist()
        expected = lane_neighbours(xs, near.rel_speed.tolist(), near.lanes, half)
        np.testing.assert_allclose(with_block[OBS_SIZE:], expected, atol=1e-6)
        present += int(sum(with_block[OBS_SIZE::3]))
    assert present > 2 * len(block)  # dense traffic: cars in several of the four places


def test_surroundings_are_those_of_the_last_step(make):
    """``surroundings`` (built when asked for) is the last step's: the cars of its
    snapshot seen from the ego, with the leader gap the step's info reports."""
    from sumo_rl_drive.env.observation import surroundings

    env = make(str(ROOT / "routes" / "highway-dense.yaml"))
    assert env.unwrapped.surroundings is None  # before the first reset
    _, info = env.reset(seed=5)
    seen = 0
    for k in range(13):
        if k:
            _, _, term, trunc, info = env.step(lane_keeping(env.unwrapped))
            assert not (term or trunc)
        if k % 3:  # not asked for at every step: the next one must not be stale
            continue
        e = env.unwrapped  # k = 0: the reset's
        near = e.surroundings
        want = surroundings(e.ego.state, e.params.length, info["lane_index"], e.nearby_cars)
        assert near.ids == want.ids and near.lanes == want.lanes
        assert near.xy.tobytes() == want.xy.tobytes()
        assert near.rel_speed.tobytes() == want.rel_speed.tobytes()
        assert near.leader_gap_m == want.leader_gap_m == info["leader_gap_m"]
        assert e.surroundings is near  # built once per step
        seen += len(near.ids)
    assert seen > 0


@pytest.mark.parametrize(
    ("centres", "want"),
    [
        ([(3.0, 0.0)], True),  # 3 m centre to centre: the 4.8 m ego and 5 m car overlap
        ([(5.5, 0.0)], False),  # 0.6 m between the bumpers
        ([(-4.0, 1.0)], True),  # behind, a little to the side
        ([(50.0, 0.0), (80.0, 3.5)], False),  # all out of reach (the early exit)
        ([(1.5, 2.3), (3.5, 0.2)], True),  # the nearest clear alongside, the next one not
        ([], False),
    ],
)
def test_the_footprint_overlap_check(centres: list[tuple[float, float]], want: bool) -> None:
    """The env's own collision test (beside SUMO's list): footprints from the observed
    cars, nearest first, as ``_observe`` passes them."""
    from sumo_rl_drive.env.observation import nearest_cars
    from sumo_rl_drive.sim.bridge import CarState, Snapshot
    from sumo_rl_drive.vehicle.model import VehicleState

    env = HighwayCruiseEnv(str(ROOT / "routes" / "highway.yaml"))  # SUMO not started
    yaw = 0.7
    ego = VehicleState(100.0, -40.0, yaw, 30.0)
    c, s = math.cos(yaw), math.sin(yaw)
    cars = {}
    for k, (x, y) in enumerate(centres):  # ego-frame centres -> SUMO's front bumpers
        cx, cy = ego.x + c * x - s * y, ego.y + s * x + c * y
        cars[f"c{k}"] = CarState(cx + 2.5 * c, cy + 2.5 * s, yaw, 30.0, 0)
    ids, xs, ys, *_ = nearest_cars(ego, env.params.length, 0, cars)
    assert len(ids) == len(centres)
    snap = Snapshot(0.0, cars, False)
    assert env._overlaps(ego, ids, xs, ys, snap) is want
    env.close()
