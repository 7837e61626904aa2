"""Reading the YAML configuration files (scenarios, agents) and saying what is wrong.

One reader for every such file and one formatter of pydantic's validation errors, so
that every bad file gives the same kind of message: one line, ``FILE: FIELD: PROBLEM
(got VALUE)``, naming what is allowed where that helps.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from sumo_rl_drive.errors import ConfigError


def read_yaml_mapping(path: Path, kind: str, empty_ok: bool = False) -> dict[str, Any]:
    """The mapping at the top of the YAML file ``path`` (``{}`` for an empty file if
    ``empty_ok``).

    Raises:
        ConfigError: the file is missing or unreadable, not YAML, or not a mapping.
    """
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: {kind} file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read {kind} file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: cannot read {kind} file (not UTF-8 text)") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid YAML"
        raise ConfigError(f"{path}: not valid YAML ({first})") from None
    if raw is None and empty_ok:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of fields at the top level")
    return raw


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
        return f"{field}: expected {allowed} (got {_input(exc, loc[:union])!r})"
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
        return f"expected a mapping of fields (got {err.get('input')!r})"
    inp = err.get("input")
    return f"{msg} (got {inp!r})" if not isinstance(inp, dict) else str(msg)
