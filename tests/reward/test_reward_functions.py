"""Evaluation functions against hand-computed values (paper §3)."""

from __future__ import annotations

import inspect
import math
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sumo_rl_drive.errors import RewardSpecError
from sumo_rl_drive.reward import functions as fx
from sumo_rl_drive.reward.functions import (
    FUNCTIONS,
    asymmetric_target,
    band,
    lower_threshold,
    target,
    two_targets,
    upper_threshold,
    validate_params,
)

E1 = math.exp(-1.0)
INF = math.inf
PAPER_E1: dict[str, Any] = {
    "o1": -0.5,
    "o2": 0.5,
    "alphas": (0.05, 0.04, 0.04, 0.05),
    "k1": 0.95,
    "k2": 0.9,
}


# --- hand values ------------------------------------------------------------------------------


def test_target() -> None:
    assert target(1.0, o=1.0, alpha=4.0) == 1.0
    # (3-1)²/4 = 1 -> e^-1, on both sides
    assert target(3.0, o=1.0, alpha=4.0) == pytest.approx(E1)
    assert target(-1.0, o=1.0, alpha=4.0) == pytest.approx(E1)
    assert target(INF, o=1.0, alpha=4.0) == 0.0
    assert target(-INF, o=1.0, alpha=4.0) == 0.0


def test_asymmetric_target_uses_each_side_tolerance() -> None:
    p = {"o": 110.0, "alpha_below": 2000.0, "alpha_above": 1000.0}
    assert asymmetric_target(110.0, **p) == 1.0
    # 90: (−20)²/2000 = 0.2; 130: 20²/1000 = 0.4
    assert asymmetric_target(90.0, **p) == pytest.approx(math.exp(-0.2))
    assert asymmetric_target(130.0, **p) == pytest.approx(math.exp(-0.4))
    # continuous at o: both pieces give exp(0) = 1
    assert asymmetric_target(110.0 - 1e-9, **p) == pytest.approx(1.0)


def test_lower_threshold() -> None:
    p = {"tau": 2.0, "alpha": 1.0}
    assert lower_threshold(1.0, **p) == pytest.approx(E1)  # (1-2)²/1 = 1
    assert lower_threshold(2.0, **p) == 1.0  # f ≥ τ -> 1
    assert lower_threshold(2.0 - 1e-9, **p) == pytest.approx(1.0)  # continuous at τ
    assert lower_threshold(50.0, **p) == 1.0
    assert lower_threshold(INF, **p) == 1.0
    assert lower_threshold(-INF, **p) == 0.0


def test_upper_threshold() -> None:
    p = {"tau": 2.0, "alpha": 1.0}
    assert upper_threshold(-50.0, **p) == 1.0
    assert upper_threshold(2.0 - 1e-9, **p) == 1.0  # f < τ -> 1
    assert upper_threshold(2.0, **p) == 1.0  # f ≥ τ: exp(0) = 1, continuous
    assert upper_threshold(3.0, **p) == pytest.approx(E1)  # (3-2)²/1 = 1
    assert upper_threshold(INF, **p) == 0.0
    assert upper_threshold(-INF, **p) == 1.0


def test_band() -> None:
    p = {"tau_low": -1.0, "tau_high": 1.0, "alpha_low": 4.0, "alpha_high": 9.0}
    assert band(0.0, **p) == 1.0
    assert band(-1.0, **p) == 1.0  # τ_low ≤ f: middle piece
    assert band(1.0, **p) == 1.0  # f ≥ τ_high: exp(0) = 1
    assert band(-1.0 - 1e-9, **p) == pytest.approx(1.0)  # continuous at τ_low
    assert band(-3.0, **p) == pytest.approx(E1)  # (−3+1)²/4 = 1
    assert band(4.0, **p) == pytest.approx(E1)  # (4−1)²/9 = 1
    assert band(INF, **p) == 0.0 and band(-INF, **p) == 0.0


def test_band_with_equal_thresholds_is_a_peak() -> None:
    p = {"tau_low": 0.0, "tau_high": 0.0, "alpha_low": 1.0, "alpha_high": 1.0}
    assert band(0.0, **p) == 1.0
    assert band(1.0, **p) == pytest.approx(E1)


def test_two_targets_paper_e1_each_piece() -> None:
    # piece 1, p = -0.7: exp(-(0.2)²/0.05) = exp(-0.8)
    assert two_targets(-0.7, **PAPER_E1) == pytest.approx(math.exp(-0.8))
    # at o1 = -0.5: piece 2 = (1-0.9)·1 + 0.9 = 1
    assert two_targets(-0.5, **PAPER_E1) == pytest.approx(1.0)
    # piece 2, p = -0.3: 0.1·exp(-(0.2)²/0.04) + 0.9 = 0.1·e^-1 + 0.9
    assert two_targets(-0.3, **PAPER_E1) == pytest.approx(0.1 * E1 + 0.9)
    # piece 3, p = 0.3: 0.05·exp(-(0.2)²/0.04) + 0.9 = 0.05·e^-1 + 0.9
    assert two_targets(0.3, **PAPER_E1) == pytest.approx(0.05 * E1 + 0.9)
    # at o2 = 0.5: piece 4 = k1·exp(0) = 0.95
    assert two_targets(0.5, **PAPER_E1) == pytest.approx(0.95)
    # piece 4, p = 0.7: 0.95·exp(-0.8)
    assert two_targets(0.7, **PAPER_E1) == pytest.approx(0.95 * math.exp(-0.8))
    assert two_targets(INF, **PAPER_E1) == 0.0 and two_targets(-INF, **PAPER_E1) == 0.0


def test_two_targets_continuous_at_o1_and_o2() -> None:
    eps = 1e-9
    # o1: piece 1 -> exp(0) = 1, piece 2 -> (1-k2) + k2 = 1
    assert two_targets(-0.5 - eps, **PAPER_E1) == pytest.approx(two_targets(-0.5, **PAPER_E1))
    # o2: piece 3 -> (k1-k2) + k2 = k1, piece 4 -> k1
    assert two_targets(0.5 - eps, **PAPER_E1) == pytest.approx(two_targets(0.5, **PAPER_E1))


def test_two_targets_paper_e1_jumps_at_midpoint() -> None:
    # At p = 0 both Gaussians are exp(-(0.5)²/0.04) = exp(-6.25) ≈ 0.00193.
    # Left limit (piece 2): 0.1·g + 0.9; value at 0 (piece 3, f ≥ midpoint): 0.05·g + 0.9.
    # Jump = (k1 - 1)·g = -0.05·0.00193 ≈ -9.65e-5: the paper's e1 is discontinuous there.
    g = math.exp(-6.25)
    assert two_targets(0.0, **PAPER_E1) == pytest.approx(0.05 * g + 0.9, abs=1e-15)
    left = two_targets(-1e-12, **PAPER_E1)
    assert left == pytest.approx(0.1 * g + 0.9, abs=1e-12)
    assert two_targets(0.0, **PAPER_E1) - left == pytest.approx(-0.05 * g, rel=1e-6)
    assert abs(-0.05 * g) > 9e-5


def test_two_targets_continuous_at_midpoint_when_k1_is_1_and_equal_alphas() -> None:
    p = {**PAPER_E1, "k1": 1.0}
    assert two_targets(-1e-12, **p) == pytest.approx(two_targets(0.0, **p), abs=1e-12)


# --- shapes, types and inf ----------------------------------------------------------------


CASES = [
    (target, {"o": 0.0, "alpha": 1.0}),
    (asymmetric_target, {"o": 0.0, "alpha_below": 2.0, "alpha_above": 1.0}),
    (lower_threshold, {"tau": 0.0, "alpha": 1.0}),
    (upper_threshold, {"tau": 0.0, "alpha": 1.0}),
    (band, {"tau_low": -1.0, "tau_high": 1.0, "alpha_low": 2.0, "alpha_high": 3.0}),
    (two_targets, PAPER_E1),
]


@pytest.mark.parametrize(("fn", "params"), CASES)
def test_float_in_float_out_and_array_matches_scalar(fn, params) -> None:
    f = np.array([[-INF, -2.0, -0.5, -0.2], [0.0, 0.3, 0.5, INF]])
    out = fn(f, **params)
    assert isinstance(out, np.ndarray) and out.shape == f.shape
    expected = [[fn(float(v), **params) for v in row] for row in f]
    assert np.allclose(out, expected, rtol=1e-12, atol=0.0)
    assert type(fn(0.25, **params)) is float
    assert type(fn(1, **params)) is float
    assert not np.isnan(out).any()


@pytest.mark.parametrize(("fn", "params"), CASES)
def test_huge_values_no_overflow_warning(fn, params) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert 0.0 <= fn(1e300, **params) <= 1.0
        assert np.all(fn(np.array([-1e300, 1e300]), **params) <= 1.0)


def test_registry_matches_signatures() -> None:
    assert set(FUNCTIONS) == {
        "target",
        "asymmetric_target",
        "lower_threshold",
        "upper_threshold",
        "band",
        "two_targets",
    }
    for name, spec in FUNCTIONS.items():
        sig = inspect.signature(getattr(fx, name))
        kwonly = [p.name for p in sig.parameters.values() if p.kind is p.KEYWORD_ONLY]
        assert list(spec.params) == kwonly


# --- parameter validation ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "params", "fragment"),
    [
        ("target", {"o": 0.0, "alpha": 0.0}, "'alpha' (a tolerance α) must be > 0"),
        ("target", {"o": 0.0, "alpha": -1.0}, "must be > 0, got -1"),
        ("target", {"o": 0.0, "alpha": math.inf}, "'alpha' must be finite"),
        ("target", {"o": math.nan, "alpha": 1.0}, "'o' must be finite"),
        ("target", {"o": "zero", "alpha": 1.0}, "'o' must be a number, got str"),
        ("target", {"o": True, "alpha": 1.0}, "'o' must be a number, got bool"),
        ("target", {"o": 0.0}, "missing parameter(s) alpha; target takes exactly: o, alpha"),
        ("target", {"o": 0.0, "alpha": 1.0, "beta": 2}, "unknown parameter(s) beta"),
        ("band", {"tau_low": 1, "tau_high": -1, "alpha_low": 1, "alpha_high": 1}, "tau_low (1)"),
        ("two_targets", {**PAPER_E1, "o1": 0.5}, "o1 (0.5) must be < o2 (0.5)"),
        ("two_targets", {**PAPER_E1, "k2": 0.96}, "need 0 <= k2 <= k1 <= 1, got k1=0.95, k2=0.96"),
        ("two_targets", {**PAPER_E1, "k1": 1.1}, "k1 <= 1"),
        ("two_targets", {**PAPER_E1, "k2": -0.1}, "0 <= k2"),
        ("two_targets", {**PAPER_E1, "alphas": (1, 2, 3)}, "list of 4 tolerances α, got 3"),
        ("two_targets", {**PAPER_E1, "alphas": (1, 2, 0, 4)}, "'alphas[2]' (a tolerance α)"),
        ("two_targets", {**PAPER_E1, "alphas": "abcd"}, "list of 4 tolerances α, got str"),
        ("gauss", {}, "unknown function 'gauss'; known functions: asymmetric_target, band"),
    ],
)
def test_validate_params_rejects(name, params, fragment) -> None:
    with pytest.raises(RewardSpecError) as err:
        validate_params(name, params)
    assert fragment in str(err.value)


def test_public_functions_validate() -> None:
    with pytest.raises(RewardSpecError, match="must be > 0"):
        target(0.0, o=0.0, alpha=0.0)
    with pytest.raises(RewardSpecError, match="tau_low"):
        band(0.0, tau_low=2.0, tau_high=1.0, alpha_low=1.0, alpha_high=1.0)


def test_validate_params_normalises() -> None:
    out = validate_params("two_targets", {**PAPER_E1, "alphas": [1, 2, 3, 4], "k1": 1})
    assert out["alphas"] == (1.0, 2.0, 3.0, 4.0) and out["k1"] == 1.0


# --- properties -------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
point = st.floats(min_value=-1e6, max_value=1e6)
alpha = st.floats(min_value=1e-6, max_value=1e6)


@st.composite
def any_function(draw: st.DrawFn) -> tuple[str, dict]:
    name = draw(st.sampled_from(sorted(FUNCTIONS)))
    if name == "target":
        return name, {"o": draw(point), "alpha": draw(alpha)}
    if name == "asymmetric_target":
        return name, {"o": draw(point), "alpha_below": draw(alpha), "alpha_above": draw(alpha)}
    if name in ("lower_threshold", "upper_threshold"):
        return name, {"tau": draw(point), "alpha": draw(alpha)}
    lo, hi = sorted((draw(point), draw(point)))
    if name == "band":
        return name, {
            "tau_low": lo,
            "tau_high": hi,
            "alpha_low": draw(alpha),
            "alpha_high": draw(alpha),
        }
    if lo == hi:
        hi = lo + 1.0
    k2, k1 = sorted((draw(st.floats(0, 1)), draw(st.floats(0, 1))))
    alphas = tuple(draw(alpha) for _ in range(4))
    return name, {"o1": lo, "o2": hi, "alphas": alphas, "k1": k1, "k2": k2}


@given(any_function(), finite)
def test_values_in_unit_interval(fn_params: tuple[str, dict], f: float) -> None:
    name, params = fn_params
    fn = FUNCTIONS[name]
    e = fn(f, **params)
    assert 0.0 <= e <= 1.0
    arr = fn(np.array([f, -f]), **params)
    assert np.all((arr >= 0.0) & (arr <= 1.0))
    assert arr[0] == pytest.approx(e, rel=1e-12, abs=1e-300)


@given(any_function())
def test_continuous_at_targets_and_thresholds(fn_params: tuple[str, dict]) -> None:
    # Every boundary except the two_targets midpoint joins its pieces continuously.
    name, params = fn_params
    fn = FUNCTIONS[name]
    for key in ("o", "tau", "tau_low", "tau_high", "o1", "o2"):
        if key in params:
            x = params[key]
            below = np.nextafter(x, -INF)
            assert fn(below, **params) == pytest.approx(fn(x, **params), abs=1e-9)
