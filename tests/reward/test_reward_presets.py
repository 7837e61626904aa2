"""The paper's presets against paper §4.2, evaluated by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_rl_drive.reward.items import StepData
from sumo_rl_drive.reward.presets import PRESETS
from sumo_rl_drive.reward.spec import load_reward

INF = math.inf


def step(v: float, p: float, ax: float, ay: float) -> StepData:
    """A step without other cars."""
    return StepData(v, 0.0, p, 0.0, ax, ay, 0.0, 0.0, 0.1, np.zeros((0, 2)), np.zeros(0), INF)


def test_names() -> None:
    assert set(PRESETS) == {
        "highway-paper",
        "circuit-paper",
        "highway-edge-margin",
        "highway-cut-in",
    }


def test_highway_terms_exactly_as_spec() -> None:
    terms = [(t.item, t.function, dict(t.params)) for t in load_reward("highway-paper").terms]
    assert terms == [
        ("speed_kmh", "asymmetric_target", {"o": 110, "alpha_below": 2000, "alpha_above": 1000}),
        (
            "lane_offset",
            "two_targets",
            {"o1": -0.5, "o2": 0.5, "alphas": (0.05, 0.04, 0.04, 0.05), "k1": 0.95, "k2": 0.9},
        ),
        ("accel_x", "band", {"tau_low": -1, "tau_high": 1, "alpha_low": 30, "alpha_high": 30}),
        ("accel_y", "band", {"tau_low": -5, "tau_high": 5, "alpha_low": 30, "alpha_high": 30}),
        ("risk", "target", {"o": 0, "alpha": 0.1}),
    ]
    assert load_reward("highway-paper").gamma == 0.99


def test_circuit_terms_exactly_as_spec() -> None:
    spec = load_reward("circuit-paper")
    terms = [(t.item, t.function, dict(t.params)) for t in spec.terms]
    assert terms == [
        ("speed_kmh", "target", {"o": 250, "alpha": 20000}),
        (
            "lane_offset",
            "band",
            {"tau_low": -0.5, "tau_high": 0.5, "alpha_low": 0.2, "alpha_high": 0.2},
        ),
        ("accel_x", "band", {"tau_low": -30, "tau_high": 10, "alpha_low": 20, "alpha_high": 20}),
        ("accel_y", "band", {"tau_low": -40, "tau_high": 40, "alpha_low": 20, "alpha_high": 20}),
    ]
    assert all(t.item != "risk" for t in spec.terms)


def test_highway_e1_and_e2_corrected_typos() -> None:
    spec = load_reward("highway-paper")
    # e1 second piece uses (p + 0.5): at p = -0.3, 0.1·exp(-(0.2)²/0.04) + 0.9
    e = spec.evaluate(step(110.0, -0.3, 0.0, 0.0)).evaluation
    assert e["e1_lane_offset"] == pytest.approx(0.1 * math.exp(-1.0) + 0.9)
    # e2 is 1 on -1 ≤ a_x < 1 and exp(0) = 1 at a_x = 1
    for ax in (-1.0, 0.0, 0.999, 1.0):
        assert spec.evaluate(step(110.0, -0.5, ax, 0.0)).evaluation["e2_accel_x"] == 1.0
    # a_x = -1 - √30: exp(-30/30) = e^-1
    low = spec.evaluate(step(110.0, -0.5, -1.0 - math.sqrt(30.0), 0.0)).evaluation
    assert low["e2_accel_x"] == pytest.approx(math.exp(-1.0))


def test_highway_passing_lane_vs_slowing_down() -> None:
    # Paper §4: at 110 km/h in the passing lane (p=0.5) e1 = 0.95 beats 90 km/h in the
    # traveling lane, e0 = exp(-400/2000) = exp(-0.2) ≈ 0.819.
    spec = load_reward("highway-paper")
    passing = spec.evaluate(step(110.0, 0.5, 0.0, 0.0)).r_tmp
    slow = spec.evaluate(step(90.0, -0.5, 0.0, 0.0)).r_tmp
    assert passing == pytest.approx(0.95)
    assert slow == pytest.approx(math.exp(-0.2))
    assert passing > slow


def test_circuit_by_hand() -> None:
    spec = load_reward("circuit-paper")
    assert spec.evaluate(step(250.0, 0.0, 0.0, 0.0)).r_tmp == 1.0
    # speed 150: exp(-100²/20000) = exp(-0.5); p = 0.7: exp(-0.2²/0.2) = exp(-0.2)
    # a_x = -35: exp(-(−35+30)²/20) = exp(-1.25); a_y = 45: exp(-(45-40)²/20) = exp(-1.25)
    out = spec.evaluate(step(150.0, 0.7, -35.0, 45.0))
    assert out.r_tmp == pytest.approx(math.exp(-0.5 - 0.2 - 1.25 - 1.25))


def test_circuit_e2_corrected_third_piece_is_continuous() -> None:
    # corrected: exp(-(a_x - 10)²/20) for a_x ≥ 10 (the paper's (a_x + 10) would give
    # exp(-400/20) ≈ 2e-9 at the threshold)
    spec = load_reward("circuit-paper")

    def e2(ax: float) -> float:
        return spec.evaluate(step(250.0, 0.0, ax, 0.0)).evaluation["e2_accel_x"]

    assert e2(10.0) == 1.0
    assert e2(np.nextafter(10.0, -INF)) == 1.0
    assert e2(10.0 + math.sqrt(20.0)) == pytest.approx(math.exp(-1.0))
    assert e2(-30.0) == 1.0


def test_edge_margin_preset_is_the_paper_preset_plus_an_edge_term() -> None:
    paper = load_reward("highway-paper")
    edge = load_reward("highway-edge-margin")
    assert edge.terms[:-1] == paper.terms
    last = edge.terms[-1]
    assert (last.item, last.function) == ("edge_margin_m", "lower_threshold")
    # exp(-(0 - 0.5)^2 / 0.05) = exp(-5) at the road edge; 1 with 0.5 m or more to spare
    assert last.bind()(0.0) == pytest.approx(math.exp(-5.0))
    assert last.bind()(0.6) == 1.0


def test_cut_in_preset_is_the_edge_margin_preset_plus_a_rear_closing_term() -> None:
    edge = load_reward("highway-edge-margin")
    cut_in = load_reward("highway-cut-in")
    assert cut_in.terms[:-1] == edge.terms
    last = cut_in.terms[-1]
    assert (last.item, last.function) == ("rear_closing_lateral_m", "lower_threshold")
    assert last.bind()(INF) == 1.0 and last.bind()(3.5) == 1.0  # none, or a lane away
    # a 130 km/h car 13 m behind, the ego 1 m into the lane change at 100 km/h
    behind = np.array([[-13.0, 2.5]])
    data = StepData(100.0, 0.5, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, behind, np.array([8.3]), INF)
    e = cut_in.evaluate(data).evaluation
    assert e["e6_rear_closing_lateral_m"] == pytest.approx(math.exp(-(0.8**2)))  # 0.53
    assert e["e6_rear_closing_lateral_m"] < 0.6 < e["e4_risk"]  # the risk term hardly sees it
    further = StepData(100.0, 0.5, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, behind / [1, 1.25],
                       np.array([8.3]), INF)  # fmt: skip
    assert cut_in.evaluate(further).evaluation["e6_rear_closing_lateral_m"] < 0.3  # 2 m off
