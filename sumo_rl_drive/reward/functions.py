"""The six evaluation functions of the process-oriented reward (paper §3).

Each maps an evaluation item ``f`` to a value in [0, 1]. All accept a float or an
``np.ndarray`` and return the same shape (float in, float out). Infinite ``f`` is handled
without NaN: a Gaussian piece far from its centre gives 0 (``target(inf) == 0``), a flat
piece gives 1 (``lower_threshold(inf) == 1``). NaN in gives NaN out.

Piece boundaries follow paper §3 exactly: the left piece is taken for ``f < o`` (or
``f < τ``), the right one for ``f ≥ o``. The functions are continuous everywhere except
``two_targets`` at the midpoint ``(o1 + o2) / 2``, where it jumps by
``(k1 - 1)·exp(-((o2 - o1)/2)²/α)`` when ``α2 == α3`` (tiny for the paper's parameters).

Parameters are validated on every public call (raising ``RewardSpecError``); the reward
spec validates once at load time and then calls :meth:`EvalFunction.bind` for a fast
scalar closure.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from sumo_rl_drive.errors import RewardSpecError

ParamValue = float | tuple[float, ...]
"""A validated parameter: a finite float, or (``alphas``) a tuple of them."""

# --- scalar kernels (validated params, plain math: the env hot path) -------------------------


# Each Gaussian piece is exp(-(d * d) / alpha), written out (a call less per term and
# step); d*d, not d**2: float ** raises OverflowError for huge d, multiplication gives inf.
_exp = math.exp


def _target_s(f: float, o: float, alpha: float) -> float:
    d = f - o
    return _exp(-(d * d) / alpha)


def _asymmetric_target_s(f: float, o: float, alpha_below: float, alpha_above: float) -> float:
    d = f - o
    return _exp(-(d * d) / (alpha_below if f < o else alpha_above))


def _lower_threshold_s(f: float, tau: float, alpha: float) -> float:
    if f < tau:
        d = f - tau
        return _exp(-(d * d) / alpha)
    return 1.0


def _upper_threshold_s(f: float, tau: float, alpha: float) -> float:
    if f < tau:
        return 1.0
    d = f - tau
    return _exp(-(d * d) / alpha)


def _band_s(
    f: float, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> float:
    if f < tau_low:
        d = f - tau_low
        return _exp(-(d * d) / alpha_low)
    if f < tau_high:
        return 1.0
    d = f - tau_high
    return _exp(-(d * d) / alpha_high)


def _two_targets_s(
    f: float, o1: float, o2: float, alphas: tuple[float, ...], k1: float, k2: float
) -> float:
    if f < o1:
        d = f - o1
        return _exp(-(d * d) / alphas[0])
    if f < 0.5 * (o1 + o2):
        d = f - o1
        return (1.0 - k2) * _exp(-(d * d) / alphas[1]) + k2
    if f < o2:
        d = f - o2
        return (k1 - k2) * _exp(-(d * d) / alphas[2]) + k2
    d = f - o2
    return k1 * _exp(-(d * d) / alphas[3])


# --- array kernels ---------------------------------------------------------------------------


def _gauss_a(d: np.ndarray, alpha: float | np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        result: np.ndarray = np.exp(-(d * d) / alpha)
    return result


def _target_a(f: np.ndarray, o: float, alpha: float) -> np.ndarray:
    return _gauss_a(f - o, alpha)


def _asymmetric_target_a(
    f: np.ndarray, o: float, alpha_below: float, alpha_above: float
) -> np.ndarray:
    return _gauss_a(f - o, np.where(f < o, alpha_below, alpha_above))


def _lower_threshold_a(f: np.ndarray, tau: float, alpha: float) -> np.ndarray:
    return np.where(f < tau, _gauss_a(f - tau, alpha), 1.0)


def _upper_threshold_a(f: np.ndarray, tau: float, alpha: float) -> np.ndarray:
    return np.where(f < tau, 1.0, _gauss_a(f - tau, alpha))


def _band_a(
    f: np.ndarray, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> np.ndarray:
    low = _gauss_a(f - tau_low, alpha_low)
    high = _gauss_a(f - tau_high, alpha_high)
    return np.where(f < tau_low, low, np.where(f < tau_high, 1.0, high))


def _two_targets_a(
    f: np.ndarray, o1: float, o2: float, alphas: tuple[float, ...], k1: float, k2: float
) -> np.ndarray:
    pieces = [
        _gauss_a(f - o1, alphas[0]),
        (1.0 - k2) * _gauss_a(f - o1, alphas[1]) + k2,
        (k1 - k2) * _gauss_a(f - o2, alphas[2]) + k2,
        k1 * _gauss_a(f - o2, alphas[3]),
    ]
    conds = [f < o1, f < 0.5 * (o1 + o2), f < o2]
    return np.select(conds, pieces[:3], default=pieces[3])


# --- parameter validation --------------------------------------------------------------------


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise RewardSpecError(f"parameter {name!r} must be a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise RewardSpecError(f"parameter {name!r} must be finite, got {x}")
    return x


def _alpha(name: str, value: Any) -> float:
    x = _number(name, value)
    if x <= 0.0:
        raise RewardSpecError(f"parameter {name!r} (a tolerance α) must be > 0, got {x:g}")
    return x


def _alphas4(name: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise RewardSpecError(
            f"parameter {name!r} must be a list of 4 tolerances α, got {type(value).__name__}"
        )
    if len(value) != 4:
        raise RewardSpecError(
            f"parameter {name!r} must be a list of 4 tolerances α, got {len(value)} values"
        )
    return tuple(_alpha(f"{name}[{i}]", v) for i, v in enumerate(value))


def _check_band(p: Mapping[str, Any]) -> None:
    if p["tau_low"] > p["tau_high"]:
        raise RewardSpecError(f"tau_low ({p['tau_low']:g}) must be <= tau_high ({p['tau_high']:g})")


def _check_two_targets(p: Mapping[str, Any]) -> None:
    o1, o2, k1, k2 = (float(p[k]) for k in ("o1", "o2", "k1", "k2"))
    if not o1 < o2:
        raise RewardSpecError(f"o1 ({o1:g}) must be < o2 ({o2:g})")
    if not 0.0 <= k2 <= k1 <= 1.0:
        raise RewardSpecError(f"need 0 <= k2 <= k1 <= 1, got k1={k1:g}, k2={k2:g}")


@dataclass(frozen=True)
class EvalFunction:
    """One evaluation function: its parameter names, validators and kernels."""

    name: str
    description: str
    params: dict[str, Callable[[str, Any], ParamValue]]
    """Parameter name → validator (returns the normalised value or raises)."""
    scalar: Callable[..., float]
    array: Callable[..., np.ndarray]
    check: Callable[[Mapping[str, Any]], None] | None = None
    """Relations between parameters (τ_low ≤ τ_high, o1 < o2, 0 ≤ k2 ≤ k1 ≤ 1)."""

    def validate(self, params: Mapping[str, Any]) -> dict[str, ParamValue]:
        """Check names, types and ranges; return the params normalised to floats/tuples."""
        if not isinstance(params, Mapping):
            raise RewardSpecError(
                f"params must be a mapping of {', '.join(self.params)}, got {type(params).__name__}"
            )
        missing = [k for k in self.params if k not in params]
        extra = sorted(str(k) for k in params if k not in self.params)
        if missing or extra:
            parts = []
            if missing:
                parts.append(f"missing parameter(s) {', '.join(missing)}")
            if extra:
                parts.append(f"unknown parameter(s) {', '.join(extra)}")
            raise RewardSpecError(
                f"{'; '.join(parts)}; {self.name} takes exactly: {', '.join(self.params)}"
            )
        out = {k: check(k, params[k]) for k, check in self.params.items()}
        if self.check is not None:
            self.check(out)
        return out

    def bind(self, params: Mapping[str, ParamValue]) -> Callable[[float], float]:
        """A scalar closure ``f -> e(f)`` for params already returned by :meth:`validate`
        (positional arguments: a call costs half a ``partial`` with keywords)."""
        scalar = self.scalar
        names = list(inspect.signature(scalar).parameters)[1:]  # after f
        args = tuple(params[name] for name in names)

        def bound(f: float) -> float:
            return scalar(f, *args)

        return bound

    @overload
    def __call__(self, f: float, **params: Any) -> float: ...
    @overload
    def __call__(self, f: np.ndarray, **params: Any) -> np.ndarray: ...
    def __call__(self, f: float | np.ndarray, **params: Any) -> float | np.ndarray:
        """Validate ``params`` and evaluate at ``f`` (float or array, same shape back)."""
        p = self.validate(params)
        if isinstance(f, np.ndarray):
            return self.array(f.astype(float, copy=False), **p)
        return float(self.scalar(float(f), **p))


FUNCTIONS: dict[str, EvalFunction] = {
    fn.name: fn
    for fn in (
        EvalFunction(
            "target",
            "exp(-(f-o)²/α): peak 1 at the target o",
            {"o": _number, "alpha": _alpha},
            _target_s,
            _target_a,
        ),
        EvalFunction(
            "asymmetric_target",
            "target with tolerance alpha_below for f < o and alpha_above for f ≥ o",
            {"o": _number, "alpha_below": _alpha, "alpha_above": _alpha},
            _asymmetric_target_s,
            _asymmetric_target_a,
        ),
        EvalFunction(
            "lower_threshold",
            "exp(-(f-τ)²/α) for f < τ, 1 for f ≥ τ (tolerates f above τ)",
            {"tau": _number, "alpha": _alpha},
            _lower_threshold_s,
            _lower_threshold_a,
        ),
        EvalFunction(
            "upper_threshold",
            "1 for f < τ, exp(-(f-τ)²/α) for f ≥ τ (tolerates f below τ)",
            {"tau": _number, "alpha": _alpha},
            _upper_threshold_s,
            _upper_threshold_a,
        ),
        EvalFunction(
            "band",
            "1 for tau_low ≤ f < tau_high, Gaussian fall-off outside",
            {"tau_low": _number, "tau_high": _number, "alpha_low": _alpha, "alpha_high": _alpha},
            _band_s,
            _band_a,
            _check_band,
        ),
        EvalFunction(
            "two_targets",
            "1 at o1, k1 at o2, floor k2 between them (k1 = priority of o2)",
            {"o1": _number, "o2": _number, "alphas": _alphas4, "k1": _number, "k2": _number},
            _two_targets_s,
            _two_targets_a,
            _check_two_targets,
        ),
    )
}
"""Every evaluation function by name."""


def validate_params(name: str, params: Mapping[str, Any]) -> dict[str, ParamValue]:
    """Validate ``params`` for the function ``name``; return them normalised.

    Raises ``RewardSpecError`` for an unknown name, missing or extra parameters, wrong
    types, α ≤ 0 or non-finite values, and violated relations between parameters.
    """
    fn = FUNCTIONS.get(name)
    if fn is None:
        raise RewardSpecError(
            f"unknown function {name!r}; known functions: {', '.join(sorted(FUNCTIONS))}"
        )
    return fn.validate(params)


@overload
def target(f: float, *, o: float, alpha: float) -> float: ...
@overload
def target(f: np.ndarray, *, o: float, alpha: float) -> np.ndarray: ...
def target(f: float | np.ndarray, *, o: float, alpha: float) -> float | np.ndarray:
    """``exp(-(f-o)²/α)``: 1 at the target ``o``, tolerance ``α > 0`` in units of f²."""
    return FUNCTIONS["target"](f, o=o, alpha=alpha)


@overload
def asymmetric_target(f: float, *, o: float, alpha_below: float, alpha_above: float) -> float: ...
@overload
def asymmetric_target(
    f: np.ndarray, *, o: float, alpha_below: float, alpha_above: float
) -> np.ndarray: ...
def asymmetric_target(
    f: float | np.ndarray, *, o: float, alpha_below: float, alpha_above: float
) -> float | np.ndarray:
    """``exp(-(f-o)²/α_below)`` for ``f < o``, ``exp(-(f-o)²/α_above)`` for ``f ≥ o``."""
    return FUNCTIONS["asymmetric_target"](f, o=o, alpha_below=alpha_below, alpha_above=alpha_above)


@overload
def lower_threshold(f: float, *, tau: float, alpha: float) -> float: ...
@overload
def lower_threshold(f: np.ndarray, *, tau: float, alpha: float) -> np.ndarray: ...
def lower_threshold(f: float | np.ndarray, *, tau: float, alpha: float) -> float | np.ndarray:
    """``exp(-(f-τ)²/α)`` for ``f < τ``, 1 for ``f ≥ τ``."""
    return FUNCTIONS["lower_threshold"](f, tau=tau, alpha=alpha)


@overload
def upper_threshold(f: float, *, tau: float, alpha: float) -> float: ...
@overload
def upper_threshold(f: np.ndarray, *, tau: float, alpha: float) -> np.ndarray: ...
def upper_threshold(f: float | np.ndarray, *, tau: float, alpha: float) -> float | np.ndarray:
    """1 for ``f < τ``, ``exp(-(f-τ)²/α)`` for ``f ≥ τ``."""
    return FUNCTIONS["upper_threshold"](f, tau=tau, alpha=alpha)


@overload
def band(
    f: float, *, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> float: ...
@overload
def band(
    f: np.ndarray, *, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> np.ndarray: ...
def band(
    f: float | np.ndarray, *, tau_low: float, tau_high: float, alpha_low: float, alpha_high: float
) -> float | np.ndarray:
    """``exp(-(f-τ_low)²/α_low)`` below ``τ_low``, 1 on ``[τ_low, τ_high)``,
    ``exp(-(f-τ_high)²/α_high)`` from ``τ_high`` on."""
    return FUNCTIONS["band"](
        f, tau_low=tau_low, tau_high=tau_high, alpha_low=alpha_low, alpha_high=alpha_high
    )


@overload
def two_targets(
    f: float, *, o1: float, o2: float, alphas: Sequence[float], k1: float, k2: float
) -> float: ...
@overload
def two_targets(
    f: np.ndarray, *, o1: float, o2: float, alphas: Sequence[float], k1: float, k2: float
) -> np.ndarray: ...
def two_targets(
    f: float | np.ndarray,
    *,
    o1: float,
    o2: float,
    alphas: Sequence[float],
    k1: float,
    k2: float,
) -> float | np.ndarray:
    """Two targets ``o1 < o2`` (paper §3, function (vi)); ``alphas`` = (α1, α2, α3, α4).

    1 at ``o1``, ``k1`` at ``o2``, dipping towards the floor ``k2`` between them;
    requires ``0 ≤ k2 ≤ k1 ≤ 1``.
    """
    return FUNCTIONS["two_targets"](f, o1=o1, o2=o2, alphas=alphas, k1=k1, k2=k2)
