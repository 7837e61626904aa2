"""The reward's fast paths against their first, plain implementations, bit for bit.

The scalar kernels write their Gaussian pieces out, ``bind`` passes parameters by
position, the field items are C-level getters and ``evaluate`` skips ``float()`` on
floats: every value must keep its bits. The reference code below is the earlier code.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from sumo_rl_drive.reward.functions import FUNCTIONS
from sumo_rl_drive.reward.items import ITEMS, StepData
from sumo_rl_drive.reward.presets import PRESETS
from sumo_rl_drive.reward.spec import RewardSpec, load_reward


def _gauss(d: float, alpha: float) -> float:
    return math.exp(-(d * d) / alpha)


def _target_s(f: float, o: float, alpha: float) -> float:
    return _gauss(f - o, alpha)


def _asymmetric_target_s(f: float, o: float, alpha_below: float, alpha_above: float) -> float:
    return _gauss(f - o, alpha_below if f < o else alpha_above)


def _lower_threshold_s(f: float, tau: float, alpha: float) -> float:
    return _gauss(f - tau, alpha) if f < tau else 1.0


def _upper_threshold_s(f: float, tau: float, alpha: float) -> float:
    return 1.0 if f < tau else _gauss(f - tau, alpha)


def _band_s(
    f: float, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> float:
    if f < tau_low:
        return _gauss(f - tau_low, alpha_low)
    if f < tau_high:
        return 1.0
    return _gauss(f - tau_high, alpha_high)


def _two_targets_s(
    f: float, o1: float, o2: float, alphas: tuple[float, ...], k1: float, k2: float
) -> float:
    if f < o1:
        return _gauss(f - o1, alphas[0])
    if f < 0.5 * (o1 + o2):
        return (1.0 - k2) * _gauss(f - o1, alphas[1]) + k2
    if f < o2:
        return (k1 - k2) * _gauss(f - o2, alphas[2]) + k2
    return k1 * _gauss(f - o2, alphas[3])


REFERENCE_KERNELS = {
    "target": _target_s,
    "asymmetric_target": _asymmetric_target_s,
    "lower_threshold": _lower_threshold_s,
    "upper_threshold": _upper_threshold_s,
    "band": _band_s,
    "two_targets": _two_targets_s,
}

PARAMS = {
    "target": {"o": 110.0, "alpha": 2000.0},
    "asymmetric_target": {"o": 110.0, "alpha_below": 2000.0, "alpha_above": 1000.0},
    "lower_threshold": {"tau": 0.5, "alpha": 0.05},
    "upper_threshold": {"tau": 3.3, "alpha": 1.0},
    "band": {"tau_low": -1.0, "tau_high": 1.0, "alpha_low": 30.0, "alpha_high": 20.0},
    "two_targets": {
        "o1": -0.5,
        "o2": 0.5,
        "alphas": (0.05, 0.04, 0.04, 0.05),
        "k1": 0.95,
        "k2": 0.9,
    },
}


def bits(value: float) -> bytes:
    return np.float64(value).tobytes()


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_bound_kernels_keep_every_bit(name: str) -> None:
    assert set(REFERENCE_KERNELS) == set(FUNCTIONS)
    rng = np.random.default_rng(7)
    params = FUNCTIONS[name].validate(PARAMS[name])
    fast = FUNCTIONS[name].bind(params)
    slow = partial(REFERENCE_KERNELS[name], **params)
    special = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e300, -1e300, 110.0, -0.5, 0.5, 1.0, -1.0]
    values = special + rng.normal(0.0, 3.0, 3000).tolist() + rng.normal(100.0, 40.0, 1000).tolist()
    for f in values:
        assert bits(fast(f)) == bits(slow(f)), (name, f)


def _reference_others(data: StepData) -> zip[tuple[list[float], float]]:
    xy = data.others_xy.reshape(-1, 2).tolist()
    return zip(xy, data.others_rel_speed.reshape(-1).tolist(), strict=True)


def _reference_risk(data: StepData) -> float:
    total = 0.0
    for x, y in data.others_xy.reshape(-1, 2).tolist():
        total += math.exp(-(x * x / 400.0 + y * y / 3.0))
    return total


def _reference_min_ttc(data: StepData) -> float:
    best = math.inf
    for (x, y), dv in _reference_others(data):
        if x > 0.0 and abs(y) < 1.75 and dv < 0.0:
            best = min(best, x / -dv)
    return best


def _reference_rear_ttc(data: StepData) -> float:
    best = math.inf
    for (x, y), dv in _reference_others(data):
        if x < 0.0 and abs(y) < 2.6 and dv > 0.0:
            best = min(best, -x / dv)
    return best


def _reference_rear_closing(data: StepData) -> float:
    best = math.inf
    for (x, y), dv in _reference_others(data):
        if x < 0.0 and dv > 0.0 and -x < 3.0 * dv:
            best = min(best, abs(y))
    return best


REFERENCE_ITEMS = {
    "jerk_x": lambda d: (d.accel_x - d.prev_accel_x) / d.dt,
    "jerk_y": lambda d: (d.accel_y - d.prev_accel_y) / d.dt,
    "risk": _reference_risk,
    "time_headway_s": ITEMS["time_headway_s"].compute,  # unchanged
    "min_ttc_s": _reference_min_ttc,
    "rear_ttc_s": _reference_rear_ttc,
    "rear_closing_lateral_m": _reference_rear_closing,
}


def _reference_item(name: str, data: StepData) -> float:
    compute = REFERENCE_ITEMS.get(name)
    return float(getattr(data, name) if compute is None else compute(data))


def _reference_evaluate(spec: RewardSpec, data: StepData) -> tuple[dict, dict, float]:
    items = {t.item: _reference_item(t.item, data) for t in spec.terms}
    evaluation = {}
    r_tmp = 1.0
    for label, term in zip(spec.labels, spec.terms, strict=True):
        e = partial(REFERENCE_KERNELS[term.function], **term.params)(items[term.item])
        evaluation[label] = e
        r_tmp *= e
    return items, evaluation, r_tmp


ALL_ITEMS = {
    "name": "all-items",
    "terms": [
        {"item": name, "function": "lower_threshold", "params": {"tau": 50.0, "alpha": 1e4}}
        for name in ITEMS
    ],
}


@pytest.mark.parametrize("preset", [*sorted(PRESETS), "all-items"])
def test_evaluate_keeps_every_bit(preset: str) -> None:
    spec = load_reward(ALL_ITEMS if preset == "all-items" else preset)
    rng = np.random.default_rng(8)
    for k in range(500):
        n = int(rng.integers(0, 11))
        xy = rng.normal(0.0, [60.0, 3.0], size=(n, 2))
        rel = rng.normal(0.0, 5.0, size=n)
        if k % 3 == 0:  # a transposed view, as the env's Surroundings hold them
            xy = np.array(xy.T).T
        data = StepData(
            float(rng.normal(100.0, 20.0)),
            float(rng.normal(0.0, 0.5)),
            float(rng.uniform(-1.0, 1.0)),
            float(rng.normal(0.0, 0.05)),
            float(rng.uniform(-3.0, 3.0)),
            float(rng.uniform(-6.0, 6.0)),
            float(rng.uniform(-3.0, 3.0)),
            float(rng.uniform(-6.0, 6.0)),
            0.1,
            xy,
            rel,
            float(rng.choice([math.inf, rng.uniform(-1.0, 80.0)])),
            float(rng.uniform(-0.5, 2.5)),
        )
        terms = spec.evaluate(data)
        items, evaluation, r_tmp = _reference_evaluate(spec, data)
        assert list(terms.items) == list(items) and list(terms.evaluation) == list(evaluation)
        for name in items:
            assert bits(terms.items[name]) == bits(items[name]), (preset, name)
            assert type(terms.items[name]) is float
        for label in evaluation:
            assert bits(terms.evaluation[label]) == bits(evaluation[label]), (preset, label)
        assert bits(terms.r_tmp) == bits(r_tmp)
        for name in ITEMS:  # every item, used by the spec or not
            assert bits(ITEMS[name].compute(data)) == bits(_reference_item(name, data)), name
