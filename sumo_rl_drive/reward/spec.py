"""The reward as data: a spec of (item, evaluation function, parameters), checked at load.

``r_tmp = Π_k e_k(f_k)``; the reward is ``r_tmp`` on ordinary steps and
``r_tmp / (1 - γ)`` when the step ends in a terminal state (truncation is not
termination). See docs/design.md, Reward, and the paper §3.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple

from sumo_rl_drive.errors import RewardSpecError
from sumo_rl_drive.reward.functions import FUNCTIONS, ParamValue, validate_params
from sumo_rl_drive.reward.items import ITEMS, StepData
from sumo_rl_drive.reward.presets import PRESETS

_SPEC_KEYS = ("name", "gamma", "terms")
_TERM_KEYS = ("item", "function", "params")


class RewardTerms(NamedTuple):
    """One step's reward breakdown (all plain floats, ready for ``info``)."""

    items: dict[str, float]
    """Item name → value (in the item's unit) for every item the spec uses."""
    evaluation: dict[str, float]
    """Term label ``e{k}_{item}`` → evaluation value in [0, 1]."""
    r_tmp: float
    """Product of the evaluation values, in [0, 1]."""


def _check_term(item: Any, function: Any, params: Any, where: str) -> dict[str, ParamValue]:
    """Validate one term; ``where`` prefixes every message (``"reward: terms[2] (..)"``)."""
    for key, value in (("item", item), ("function", function)):
        if not isinstance(value, str):
            raise RewardSpecError(f"{where}: {key!r} must be a string, got {type(value).__name__}")
    if item not in ITEMS:
        raise RewardSpecError(
            f"{where}: unknown item {item!r}; known items: {', '.join(sorted(ITEMS))}"
        )
    if function not in FUNCTIONS:
        raise RewardSpecError(
            f"{where}: unknown function {function!r}; "
            f"known functions: {', '.join(sorted(FUNCTIONS))}"
        )
    try:
        return validate_params(function, params)
    except RewardSpecError as err:
        raise RewardSpecError(f"{where}: {err}") from None


def _check_gamma(gamma: Any, where: str) -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, (int, float)):
        raise RewardSpecError(
            f"{where}: gamma must be a number in (0, 1), got {type(gamma).__name__}"
        )
    if not 0.0 < gamma < 1.0:
        raise RewardSpecError(f"{where}: gamma must be in (0, 1) exclusive, got {gamma}")
    return float(gamma)


@dataclass(frozen=True)
class RewardTerm:
    """One factor of the reward: ``function(item, **params)``; validated when built."""

    item: str
    """Name of an evaluation item in :data:`~sumo_rl_drive.reward.items.ITEMS`."""
    function: str
    """Name of an evaluation function in :data:`~sumo_rl_drive.reward.functions.FUNCTIONS`."""
    params: Mapping[str, ParamValue]
    """The function's parameters (in the item's unit; α in unit²), normalised to floats."""

    def __post_init__(self) -> None:
        where = f"RewardTerm ({self.item}/{self.function})"
        params = _check_term(self.item, self.function, self.params, where)
        object.__setattr__(self, "params", MappingProxyType(params))

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and deepcopy rebuild the term through its constructor (re-validated), since
        # the read-only params mapping itself cannot be pickled
        return (RewardTerm, (self.item, self.function, dict(self.params)))

    def bind(self) -> Callable[[float], float]:
        """The fast scalar evaluation ``f -> e(f)`` of this term."""
        return FUNCTIONS[self.function].bind(self.params)

    def to_dict(self) -> dict[str, Any]:
        """The inline shape ``{item, function, params}`` (sequences as lists, for YAML)."""
        params = {k: list(v) if isinstance(v, tuple) else v for k, v in self.params.items()}
        return {"item": self.item, "function": self.function, "params": params}


@dataclass(frozen=True, kw_only=True)
class RewardSpec:
    """A reward: the product of its terms' evaluation values, with the terminal rule."""

    name: str
    """Preset name, or a label for an inline spec (shown in logs and reports)."""
    gamma: float = 0.99
    """Discount factor of the terminal rule ``r = r_tmp / (1 - γ)``, 0 < γ < 1."""
    terms: tuple[RewardTerm, ...]
    """The factors, at least one; labelled ``e{k}_{item}`` in order."""

    _items: tuple[tuple[str, Callable[[StepData], float]], ...] = field(
        init=False, repr=False, compare=False
    )
    _evals: tuple[tuple[str, str, Callable[[float], float]], ...] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        where = f"RewardSpec {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise RewardSpecError(f"{where}: name must be a non-empty string")
        object.__setattr__(self, "gamma", _check_gamma(self.gamma, where))
        terms = tuple(self.terms)
        if not terms or not all(isinstance(t, RewardTerm) for t in terms):
            raise RewardSpecError(f"{where}: terms must be a non-empty sequence of RewardTerm")
        object.__setattr__(self, "terms", terms)
        used = dict.fromkeys(t.item for t in terms)
        object.__setattr__(self, "_items", tuple((n, ITEMS[n].compute) for n in used))
        labelled = zip(self.labels, terms, strict=True)
        evals = tuple((label, t.item, t.bind()) for label, t in labelled)
        object.__setattr__(self, "_evals", evals)

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and deepcopy rebuild the spec through its constructor: the bound
        # evaluation functions (closures) cannot be pickled, and are derived anyway
        return (_rebuild_spec, (self.name, self.gamma, self.terms))

    @property
    def labels(self) -> tuple[str, ...]:
        """Term labels ``e{k}_{item}``, the keys of :attr:`RewardTerms.evaluation`."""
        return tuple(f"e{k}_{t.item}" for k, t in enumerate(self.terms))

    def evaluate(self, data: StepData) -> RewardTerms:
        """Compute each used item once, evaluate every term, and multiply."""
        items = {}
        for name, compute in self._items:
            value = compute(data)
            items[name] = value if type(value) is float else float(value)
        evaluation: dict[str, float] = {}
        r_tmp = 1.0
        for label, item, fn in self._evals:
            e = fn(items[item])
            evaluation[label] = e
            r_tmp *= e
        return tuple.__new__(RewardTerms, (items, evaluation, r_tmp))  # without its __new__ call

    def reward(self, r_tmp: float, terminated: bool) -> float:
        """``r_tmp / (1 - γ)`` if the step reached a terminal state, else ``r_tmp``.

        Pass ``terminated`` only (collision, leaving the road), never truncation.
        """
        return r_tmp / (1.0 - self.gamma) if terminated else r_tmp

    def to_dict(self) -> dict[str, Any]:
        """The inline shape ``{name, gamma, terms: [...]}``; round-trips through
        :func:`load_reward`."""
        return {"name": self.name, "gamma": self.gamma, "terms": [t.to_dict() for t in self.terms]}


def _rebuild_spec(name: str, gamma: float, terms: tuple[RewardTerm, ...]) -> RewardSpec:
    """:class:`RewardSpec` from positional fields (its constructor is keyword-only)."""
    return RewardSpec(name=name, gamma=gamma, terms=terms)


def load_reward(obj: str | Mapping[str, Any], source: str = "reward") -> RewardSpec:
    """Build a :class:`RewardSpec` from a preset name or an inline mapping.

    The mapping shape is ``{name?: str, gamma?: float (default 0.99), terms: [{item,
    function, params}, ...]}``. ``source`` (e.g. the scenario file and key) starts every
    error message. Raises ``RewardSpecError`` naming the entry, the fault and what is allowed.
    """
    if isinstance(obj, str):
        if obj not in PRESETS:
            raise RewardSpecError(
                f"{source}: unknown reward preset {obj!r}; "
                f"known presets: {', '.join(sorted(PRESETS))}"
            )
        return _from_mapping(PRESETS[obj], f"{source} (preset {obj})", obj)
    if isinstance(obj, Mapping):
        return _from_mapping(obj, source, "inline")
    raise RewardSpecError(
        f"{source}: a reward must be a preset name or a mapping with keys "
        f"{', '.join(_SPEC_KEYS)}, got {type(obj).__name__}"
    )


def _keys(
    obj: Mapping[str, Any], allowed: Sequence[str], required: Sequence[str], where: str
) -> None:
    unknown = sorted(str(k) for k in obj if k not in allowed)
    if unknown:
        raise RewardSpecError(
            f"{where}: unknown key(s) {', '.join(unknown)}; allowed keys: {', '.join(allowed)}"
        )
    missing = [k for k in required if k not in obj]
    if missing:
        raise RewardSpecError(
            f"{where}: missing key(s) {', '.join(missing)}; required: {', '.join(required)}"
        )


def _from_mapping(obj: Mapping[str, Any], source: str, default_name: str) -> RewardSpec:
    _keys(obj, _SPEC_KEYS, ("terms",), source)
    name = obj.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise RewardSpecError(f"{source}: name must be a non-empty string, got {name!r}")
    gamma = _check_gamma(obj.get("gamma", 0.99), source)
    raw = obj["terms"]
    if isinstance(raw, (str, bytes, Mapping)) or not isinstance(raw, Sequence) or not raw:
        raise RewardSpecError(
            f"{source}: terms must be a non-empty list of {{item, function, params}} mappings"
        )
    terms = []
    for i, entry in enumerate(raw):
        if not isinstance(entry, Mapping):
            raise RewardSpecError(
                f"{source}: terms[{i}] must be a mapping with keys {', '.join(_TERM_KEYS)}, "
                f"got {type(entry).__name__}"
            )
        where = f"{source}: terms[{i}] ({entry.get('item')}/{entry.get('function')})"
        _keys(entry, _TERM_KEYS, _TERM_KEYS, where)
        params = _check_term(entry["item"], entry["function"], entry["params"], where)
        terms.append(RewardTerm(entry["item"], entry["function"], params))
    return RewardSpec(name=name, gamma=gamma, terms=tuple(terms))
