"""The build step that puts the shipped data into the package (docs/design.md, Shipped data).

Everything else is declared in pyproject.toml. The repository keeps its data at the top
(``routes/``, ``networks/``, ``agents/``); ``build_py`` copies the files of
:data:`SHIPPED_DATA` into the built package as ``sumo_rl_drive/data/<folder>/``, the
same layout, so scenario files still find their networks by their relative path
(``../networks/...``). An editable install copies nothing: ``sumo_rl_drive/builtin.py``
then reads the checkout's folders themselves.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA_DIR = Path("sumo_rl_drive", "data")

# folder -> file patterns relative to it, not recursive (agents/highway-a3c/, the policy's training
# reports and plots, stays out); sumo_rl_drive/builtin.py's SHIPPED_DATA, a test compares
SHIPPED_DATA = {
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


def shipped_files() -> list[tuple[Path, Path]]:
    """``(source, path in the package)`` of every shipped file."""
    pairs = []
    for folder, patterns in SHIPPED_DATA.items():
        files = sorted({p for pattern in patterns for p in (ROOT / folder).glob(pattern)})
        if not files:
            raise RuntimeError(f"{ROOT / folder}: no {' '.join(patterns)} to ship")
        pairs += [(f, DATA_DIR / f.relative_to(ROOT)) for f in files if f.is_file()]
    return pairs


class BuildPyWithData(build_py):
    """``build_py`` that also copies the shipped data into the built package."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / DATA_DIR
        if target.exists():
            shutil.rmtree(target)  # no file of an earlier build stays
        for source, rel in shipped_files():
            dest = Path(self.build_lib) / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, dest)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = list(super().get_outputs(include_bytecode))
        if not getattr(self, "editable_mode", False):
            outputs += [str(Path(self.build_lib) / rel) for _, rel in shipped_files()]
        return outputs


setup(cmdclass={"build_py": BuildPyWithData})
