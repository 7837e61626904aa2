"""Reading the YAML configuration files (scenarios, agents) and saying what is wrong.

One reader for every such file and one formatter of pydantic's validation errors, so
that every bad file gives the same kind of message: one line, ``FILE: FIELD: PROBLEM
(got VALUE)``, naming what is allowed where that helps.
"""

from __future__ import annotations

import reprlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError, ValidationInfo

from sumo_rl_drive.errors import ConfigError

MAX_FILE_BYTES = 1_000_000  # a config file is a page of YAML, not this
MAX_NODES = 100_000  # YAML nodes after alias expansion (a "billion laughs" file has 1e9)

_echo = reprlib.Repr()  # keyword arguments only from Python 3.12
_echo.maxlevel, _echo.maxlist, _echo.maxtuple, _echo.maxdict = 2, 6, 6, 6
_echo.maxstring = _echo.maxother = 60


def short_repr(value: Any) -> str:
    """``repr(value)``, bounded to about 100 characters however big ``value`` is."""
    text = _echo.repr(value)
    return text if len(text) <= 100 else text[:97] + "..."


def read_yaml_mapping(path: Path, kind: str, empty_ok: bool = False) -> dict[str, Any]:
    """The mapping at the top of the YAML file ``path`` (``{}`` for an empty file if
    ``empty_ok``).

    Raises:
        ConfigError: the file is missing, unreadable, not UTF-8, over
            :data:`MAX_FILE_BYTES`, not YAML (duplicate keys included), nested too deeply,
            over :data:`MAX_NODES` with its aliases expanded, or not a mapping.
    """
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: {kind} file over {MAX_FILE_BYTES} bytes")
        raw = _load(path.read_text(encoding="utf-8"), path)
    except FileNotFoundError:
        raise ConfigError(f"{path}: {kind} file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read {kind} file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: cannot read {kind} file (not UTF-8 text)") from None
    except RecursionError:
        raise ConfigError(f"{path}: {kind} file nested too deeply") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid YAML"
        raise ConfigError(f"{path}: not valid YAML ({first})") from None
    if raw is None and empty_ok:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of fields at the top level")
    return raw


class _DuplicateKey(yaml.YAMLError):
    pass


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses duplicate keys (the last would win silently)."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                line = key_node.start_mark.line + 1
                raise _DuplicateKey(f"duplicate key {short_repr(key)} on line {line}")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _load(text: str, path: Path) -> Any:
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_size(node, {}) > MAX_NODES:
            raise ConfigError(f"{path}: over {MAX_NODES} YAML nodes with its aliases expanded")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _expanded_size(node: Any, memo: dict[int, int]) -> int:
    """Nodes below ``node`` with every alias expanded (each shared node counted once per
    use, computed once)."""
    if id(node) in memo:
        return memo[id(node)]
    memo[id(node)] = MAX_NODES + 1  # a node inside itself (a recursive alias): too big
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_expanded_size(n, memo) for n in node.value)
    elif isinstance(node, yaml.MappingNode):
        size += sum(_expanded_size(k, memo) + _expanded_size(v, memo) for k, v in node.value)
    memo[id(node)] = min(size, MAX_NODES + 1)
    return memo[id(node)]


def reject_bool_numbers(cls: type[BaseModel], value: Any, info: ValidationInfo) -> Any:
    """A before-validator for every field: YAML's ``true``/``false`` are not numbers (pydantic
    would read ``true`` as 1) unless the field takes a bool."""
    field = cls.model_fields.get(info.field_name or "")
    takes_bool = field is not None and (
        field.annotation is bool or bool in get_args(field.annotation)
    )
    items = value if isinstance(value, list | tuple) else [value]
    if not takes_bool and any(isinstance(v, bool) for v in items):
        raise ValueError(f"expected a number or a name, not {value!r}")
    return value


def describe_validation_error(
    exc: ValidationError, model: type[BaseModel], union_allowed: Mapping[str, str] = {}
) -> str:
    """One line for the first error of ``exc`` (raised validating ``model``): the dotted
    field, the problem and the input. ``union_allowed`` says, per field name, what a field
    with several accepted forms allows (pydantic reports each alternative apart)."""
    err = exc.errors()[0]
    loc = [p for p in err["loc"] if not str(p).startswith("function-")]
    more = f" (+{exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    union = next((i for i, p in enumerate(loc) if _is_union_tag(p)), None)
    if union is not None and union > 0:
        field = ".".join(str(p) for p in loc[:union])
        allowed = union_allowed.get(str(loc[union - 1]), "one of the documented forms")
        return f"{field}: expected {allowed} (got {short_repr(_input(exc, loc[:union]))})"
    if not loc:  # a check across fields: its message names them
        return f"{_message(err, model, ())}{more}"
    return f"{'.'.join(str(p) for p in loc)}: {_message(err, model, tuple(loc))}{more}"


def _is_union_tag(p: Any) -> bool:
    """Whether a pydantic error location part names a union alternative, not a field."""
    return isinstance(p, str) and (p in ("float", "int", "str", "bool") or "[" in p)


def _input(e: ValidationError, field_loc: list[Any]) -> Any:
    """The raw input of the union field at ``field_loc`` (not one of its items)."""
    for err in e.errors():
        if len(err["loc"]) == len(field_loc) + 1:  # the field plus an alternative's tag
            return err.get("input")
    return e.errors()[0].get("input")


def allowed_keys(model: type[BaseModel], parent: tuple[Any, ...]) -> list[str]:
    """Field names of the (nested) model at location ``parent`` of ``model``."""
    for p in parent:
        info = model.model_fields.get(str(p))
        ann = info.annotation if info else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return []
        model = ann
    return [k for k, info in model.model_fields.items() if not info.exclude]


def _message(err: Any, model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        allowed = allowed_keys(model, loc[:-1])
        return f"unknown field; allowed: {', '.join(allowed)}" if allowed else "unknown field"
    if kind == "missing":
        return "missing field"
    if kind == "value_error":
        return str(msg).removeprefix("Value error, ")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"expected a mapping of fields (got {short_repr(err.get('input'))})"
    inp = err.get("input")
    return f"{msg} (got {short_repr(inp)})" if not isinstance(inp, dict) else str(msg)
