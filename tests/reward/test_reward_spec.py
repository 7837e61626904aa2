"""RewardSpec: loading, validation messages, evaluation and the terminal rule."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from sumo_rl_drive.errors import RewardSpecError
from sumo_rl_drive.reward import items as items_mod
from sumo_rl_drive.reward.items import ITEMS, Item, StepData
from sumo_rl_drive.reward.presets import PRESETS
from sumo_rl_drive.reward.spec import RewardSpec, RewardTerm, load_reward

INF = math.inf


def step(
    speed_kmh: float = 110.0,
    lane_offset: float = -0.5,
    accel_x: float = 0.0,
    accel_y: float = 0.0,
    xy: list[tuple[float, float]] | None = None,
) -> StepData:
    others = np.array(xy or [], dtype=float).reshape(-1, 2)
    return StepData(
        speed_kmh,
        0.0,
        lane_offset,
        0.0,
        accel_x,
        accel_y,
        0.0,
        0.0,
        0.1,
        others,
        np.zeros(len(others)),
        INF,
    )


def inline() -> dict[str, Any]:
    return copy.deepcopy(PRESETS["highway-paper"])


# --- evaluation -----------------------------------------------------------------------------


def test_highway_ideal_step_is_one() -> None:
    spec = load_reward("highway-paper")
    out = spec.evaluate(step())
    assert out.r_tmp == 1.0
    assert list(out.evaluation) == [
        "e0_speed_kmh",
        "e1_lane_offset",
        "e2_accel_x",
        "e3_accel_y",
        "e4_risk",
    ]
    assert out.items == {
        "speed_kmh": 110.0,
        "lane_offset": -0.5,
        "accel_x": 0.0,
        "accel_y": 0.0,
        "risk": 0.0,
    }
    assert spec.labels == tuple(out.evaluation)


def test_highway_car_ahead() -> None:
    out = load_reward("highway-paper").evaluate(step(xy=[(30.0, 0.0)]))
    # risk = exp(-900/400) = exp(-2.25) ≈ 0.1054; e4 = exp(-0.1054²/0.1) ≈ 0.8949
    risk = math.exp(-2.25)
    assert out.items["risk"] == pytest.approx(0.1054, abs=1e-4)
    assert out.evaluation["e4_risk"] == pytest.approx(math.exp(-(risk**2) / 0.1))
    assert out.evaluation["e4_risk"] == pytest.approx(0.8949, abs=1e-4)
    assert out.r_tmp == pytest.approx(out.evaluation["e4_risk"])


def test_highway_mixed_step_by_hand() -> None:
    out = load_reward("highway-paper").evaluate(step(90.0, 0.5, 2.0, -6.0))
    # e0 = exp(-20²/2000) = exp(-0.2); e1 = k1 = 0.95 at o2
    # e2 = exp(-(2-1)²/30); e3 = exp(-(-6+5)²/30); e4 = 1 (no cars)
    expected = math.exp(-0.2) * 0.95 * math.exp(-1 / 30) * math.exp(-1 / 30)
    assert out.evaluation["e0_speed_kmh"] == pytest.approx(math.exp(-0.2))
    assert out.evaluation["e1_lane_offset"] == pytest.approx(0.95)
    assert out.evaluation["e4_risk"] == 1.0
    assert out.r_tmp == pytest.approx(expected)


def test_each_item_computed_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    def speed(d: StepData) -> float:
        calls.append(1)
        return d.speed_kmh

    monkeypatch.setitem(ITEMS, "speed_kmh", Item("speed_kmh", "counted", "km/h", speed))
    spec = load_reward(
        {
            "terms": [
                {"item": "speed_kmh", "function": "target", "params": {"o": 100, "alpha": 100}},
                {
                    "item": "speed_kmh",
                    "function": "lower_threshold",
                    "params": {"tau": 80, "alpha": 100},
                },
            ]
        }
    )
    out = spec.evaluate(step(speed_kmh=90.0))
    assert len(calls) == 1
    # e0 = exp(-(90-100)²/100) = e^-1; e1 = 1 (90 ≥ 80)
    assert out.evaluation == {"e0_speed_kmh": pytest.approx(math.exp(-1)), "e1_speed_kmh": 1.0}
    assert items_mod.ITEMS is ITEMS


@given(
    st.floats(-200, 300),
    st.floats(-2, 2),
    st.floats(-60, 60),
    st.floats(-60, 60),
    st.lists(st.tuples(st.floats(-200, 200), st.floats(-10, 10)), max_size=10),
)
def test_product_in_unit_interval(v: float, p: float, ax: float, ay: float, xy: list) -> None:
    for name in PRESETS:
        out = load_reward(name).evaluate(step(v, p, ax, ay, xy))
        assert all(0.0 <= e <= 1.0 for e in out.evaluation.values())
        assert 0.0 <= out.r_tmp <= 1.0
        assert out.r_tmp == pytest.approx(math.prod(out.evaluation.values()))


def test_terminal_rule() -> None:
    spec = load_reward("highway-paper")
    assert spec.reward(0.5, terminated=False) == 0.5
    assert spec.reward(0.5, terminated=True) == pytest.approx(50.0)  # 0.5 / (1 - 0.99)
    assert spec.reward(1.0, terminated=True) == pytest.approx(100.0)
    other = load_reward({**inline(), "gamma": 0.9})
    assert other.reward(0.5, terminated=True) == pytest.approx(5.0)  # 0.5 / 0.1


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_to_dict_round_trips(name: str) -> None:
    spec = load_reward(name)
    assert load_reward(spec.to_dict()) == spec
    assert load_reward(yaml.safe_load(yaml.safe_dump(spec.to_dict()))) == spec


def test_inline_defaults_and_name() -> None:
    spec = load_reward({"terms": inline()["terms"]})
    assert spec.gamma == 0.99 and spec.name == "inline"
    assert load_reward({**inline(), "name": "mine"}).name == "mine"
    assert load_reward("highway-paper").name == "highway-paper"


def test_direct_construction_validates() -> None:
    term = RewardTerm("risk", "target", {"o": 0, "alpha": 0.1})
    assert term.params == {"o": 0.0, "alpha": 0.1}
    with pytest.raises(RewardSpecError, match="gamma must be in"):
        RewardSpec(name="x", gamma=1.0, terms=(term,))
    with pytest.raises(RewardSpecError, match="non-empty sequence"):
        RewardSpec(name="x", terms=())
    with pytest.raises(RewardSpecError, match=r"RewardTerm \(riks/target\): unknown item 'riks'"):
        RewardTerm("riks", "target", {"o": 0, "alpha": 0.1})


# --- bad specs ------------------------------------------------------------------------------


def with_term(i: int, **changes: Any) -> dict[str, Any]:
    spec = inline()
    spec["terms"][i].update(changes)
    return spec


def with_params(i: int, **changes: Any) -> dict[str, Any]:
    spec = inline()
    spec["terms"][i]["params"].update(changes)
    return spec


def drop_param(i: int, key: str) -> dict[str, Any]:
    spec = inline()
    del spec["terms"][i]["params"][key]
    return spec


SRC = "scenarios/highway.yaml: reward"

BAD: dict[str, tuple[Any, list[str]]] = {
    "unknown item": (
        with_term(0, item="speed"),
        ["terms[0] (speed/asymmetric_target)", "unknown item 'speed'", "known items:", "speed_kmh"],
    ),
    "unknown function": (
        with_term(2, function="bandpass"),
        [
            "terms[2] (accel_x/bandpass)",
            "unknown function 'bandpass'",
            "known functions:",
            "band, lower_threshold",
        ],
    ),
    "missing param": (
        drop_param(4, "alpha"),
        ["terms[4] (risk/target)", "missing parameter(s) alpha", "exactly: o, alpha"],
    ),
    "extra param": (
        with_params(4, weight=2.0),
        ["terms[4] (risk/target)", "unknown parameter(s) weight", "exactly: o, alpha"],
    ),
    "alpha <= 0": (
        with_params(2, alpha_low=0.0),
        ["terms[2] (accel_x/band)", "'alpha_low'", "must be > 0, got 0"],
    ),
    "tau_low > tau_high": (
        with_params(3, tau_low=6.0),
        ["terms[3] (accel_y/band)", "tau_low (6) must be <= tau_high (5)"],
    ),
    "o1 >= o2": (
        with_params(1, o1=0.5),
        ["terms[1] (lane_offset/two_targets)", "o1 (0.5) must be < o2 (0.5)"],
    ),
    "k2 > k1": (
        with_params(1, k2=0.99),
        ["terms[1] (lane_offset/two_targets)", "0 <= k2 <= k1 <= 1", "k2=0.99"],
    ),
    "gamma 1": ({**inline(), "gamma": 1.0}, ["gamma must be in (0, 1) exclusive, got 1.0"]),
    "gamma 0": ({**inline(), "gamma": 0}, ["gamma must be in (0, 1) exclusive, got 0"]),
    "gamma str": ({**inline(), "gamma": "0.99"}, ["gamma must be a number in (0, 1), got str"]),
    "gamma bool": ({**inline(), "gamma": True}, ["gamma must be a number", "got bool"]),
    "param wrong type": (
        with_params(0, o="fast"),
        ["terms[0] (speed_kmh/asymmetric_target)", "'o' must be a number, got str"],
    ),
    "item wrong type": (with_term(0, item=3), ["terms[0] (3/", "'item' must be a string, got int"]),
    "params wrong type": (
        with_term(4, params=[0, 0.1]),
        ["terms[4] (risk/target)", "params must be a mapping of o, alpha, got list"],
    ),
    "unknown top key": (
        {**inline(), "gama": 0.9},
        ["unknown key(s) gama; allowed keys: name, gamma, terms"],
    ),
    "missing terms": ({"gamma": 0.99}, ["missing key(s) terms"]),
    "terms not list": ({"terms": "speed_kmh"}, ["terms must be a non-empty list"]),
    "terms empty": ({"terms": []}, ["terms must be a non-empty list"]),
    "entry not mapping": ({"terms": ["speed_kmh"]}, ["terms[0] must be a mapping", "got str"]),
    "unknown term key": (
        with_term(4, weight=1.0),
        ["terms[4] (risk/target)", "unknown key(s) weight; allowed keys: item, function, params"],
    ),
    "missing term key": (
        {"terms": [{"item": "risk", "function": "target"}]},
        ["terms[0] (risk/target)", "missing key(s) params"],
    ),
    "not a mapping": (42, ["a reward must be a preset name or a mapping", "got int"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_spec_rejected_with_message(case: str) -> None:
    obj, fragments = BAD[case]
    with pytest.raises(RewardSpecError) as err:
        load_reward(obj, source=SRC)
    msg = str(err.value)
    assert msg.startswith(SRC + ": ")
    assert "\n" not in msg
    for fragment in fragments:
        assert fragment in msg, (fragment, msg)


def test_unknown_preset() -> None:
    with pytest.raises(RewardSpecError) as err:
        load_reward("highway", source=SRC)
    assert str(err.value) == (
        f"{SRC}: unknown reward preset 'highway'; known presets: "
        "circuit-paper, highway-cut-in, highway-edge-margin, highway-paper"
    )


def test_loading_does_not_mutate_presets() -> None:
    before = copy.deepcopy(PRESETS)
    load_reward("highway-paper")
    load_reward(inline())
    assert before == PRESETS
