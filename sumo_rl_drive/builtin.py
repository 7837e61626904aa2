"""The shipped data, and names for it: scenario files, networks, agent files, policies.

Where it lives (docs/design.md, Shipped data): a built package (wheel) carries a copy in
``sumo_rl_drive/data/`` with the repository's layout, ``routes/*.yaml``,
``networks/*.xml``, ``agents/*.yaml`` and ``agents/*.pt`` (copied in by the build step in
``setup.py``), so scenario files find their networks by the same relative path
(``../networks/...``). An editable install has no such folder and reads the checkout's
top-level ``routes/``, ``networks/`` and ``agents/`` themselves.

Names: wherever a scenario, agent or checkpoint file is taken, a bare name (a ``str``
with no ``/`` and no extension, e.g. ``highway``) is the shipped file of that kind
(``routes/highway.yaml``, ``agents/a3c-paper.yaml``, ``agents/highway-a3c.pt``); anything
else, and every :class:`~pathlib.Path`, is a path, as given. An unknown name is a
one-line :class:`~sumo_rl_drive.errors.ConfigError` listing the shipped names.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TypeGuard

from sumo_rl_drive.errors import ConfigError

PACKAGE_DIR = Path(__file__).resolve().parent
INSTALLED_DATA = PACKAGE_DIR / "data"
"""The installed package's copy of the shipped data (absent in a checkout)."""

SHIPPED_DATA: dict[str, tuple[str, ...]] = {
    "routes": (
        "*.yaml",
        "generalist/*.yaml",
        "validation/*.yaml",
        "circuits/*.yaml",
        "circuits-check/*.yaml",
    ),
    "networks": ("*.xml", "courses/*.yaml"),
    "agents": ("*.yaml", "*.pt"),
}
"""What a built package ships: top-level folder -> file patterns (not recursive). The
build step in ``setup.py`` copies the same (a test compares the two)."""

DEFAULT_SCENARIO = "highway"
DEFAULT_AGENT = "a3c-paper"
DEFAULT_CHECKPOINT = "highway-a3c"  # evaluate --policy a3c's


@dataclass(frozen=True)
class Kind:
    """A kind of shipped file: what it is called, its folder and its suffix."""

    what: str
    folder: str
    suffix: str


SCENARIO = Kind("scenario", "routes", ".yaml")
AGENT = Kind("agent", "agents", ".yaml")
CHECKPOINT = Kind("checkpoint", "agents", ".pt")


def data_root() -> Path:
    """The folder holding the shipped ``routes/``, ``networks/`` and ``agents/``: the
    installed package's ``sumo_rl_drive/data/``, else the checkout around the package.

    Raises:
        ConfigError: neither exists (a package built without its data).
    """
    if (INSTALLED_DATA / SCENARIO.folder).is_dir():
        return INSTALLED_DATA
    checkout = PACKAGE_DIR.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / SCENARIO.folder).is_dir():
        return checkout
    raise ConfigError(
        f"{PACKAGE_DIR}: the shipped data is missing (no {INSTALLED_DATA} and no checkout's "
        f"{SCENARIO.folder}/ beside the package); give file paths"
    )


def is_name(value: str | Path) -> TypeGuard[str]:
    """Whether ``value`` is a bare name (a ``str`` with no path separator and no
    extension) rather than a path."""
    if not isinstance(value, str) or value in ("", ".", ".."):
        return False
    if any(sep and sep in value for sep in ("/", os.sep, os.altsep)):
        return False
    return not Path(value).suffix


def names(kind: Kind) -> list[str]:
    """The shipped names of ``kind``, sorted."""
    folder = data_root() / kind.folder
    return sorted(p.name.removesuffix(kind.suffix) for p in folder.glob(f"*{kind.suffix}"))


def shipped_path(kind: Kind, name: str) -> Path:
    """The shipped file of ``kind`` called ``name``.

    Raises:
        ConfigError: no such shipped file; the message lists the shipped names.
    """
    path = data_root() / kind.folder / f"{name}{kind.suffix}"
    if is_name(name) and path.is_file():
        return path
    raise ConfigError(
        f"{name}: no shipped {kind.what} of that name; shipped: {', '.join(names(kind))} "
        f"(a path has a / or an extension)"
    )


def resolve(kind: Kind, value: str | Path) -> Path:
    """``value`` as a file: a bare name is the shipped file of ``kind``, a path stays
    the path (checked later, by whoever reads it)."""
    return shipped_path(kind, value) if is_name(value) else Path(value)


def resolve_scenario(value: str | Path) -> Path:
    """A scenario file from a name (``highway`` -> the shipped ``routes/highway.yaml``)
    or a path."""
    return resolve(SCENARIO, value)


def resolve_agent(value: str | Path) -> Path:
    """An agent file from a name (``a3c-road-frame``) or a path."""
    return resolve(AGENT, value)


def resolve_checkpoint(value: str | Path) -> Path:
    """A checkpoint file from a name (``highway-a3c``) or a path."""
    return resolve(CHECKPOINT, value)


def describe(path: Path) -> str:
    """The first sentence of a YAML file's leading comment (at most ~100 characters)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(part for part in lines if part)
    if ". " in text:
        text = text[: text.index(". ") + 1]
    return text if len(text) <= 100 else text[:97].rstrip() + "..."


def listing(kind: Kind) -> list[tuple[str, str]]:
    """``(name, one-line description)`` of each shipped file of ``kind``."""
    rows = []
    for name in names(kind):
        path = shipped_path(kind, name)
        if kind.suffix == ".yaml":
            text = describe(path)
        else:
            default = " (evaluate --policy a3c's default)" if name == DEFAULT_CHECKPOINT else ""
            text = f"policy checkpoint, {path.stat().st_size / 1e6:.1f} MB{default}"
        rows.append((name, text))
    return rows


def format_listing(rows: list[tuple[str, str]]) -> str:
    """One line per name: the name, padded, then its description (no final newline)."""
    width = max((len(name) for name, _ in rows), default=0)
    return "\n".join(f"{name:<{width}}  {text}".rstrip() for name, text in rows)
