"""Which code a process runs: a digest of the package's Python source.

A spawned worker imports the package afresh, so code edited while a run trains would
reach the workers started later (replacements, or all of them after ``--resume``) but
not the others. The trainer puts its digest in every worker's spec; a worker whose
source differs stops the run with an error instead of training a different env.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 (first 16 hex digits) over the relative paths and bytes of every ``.py``
    file below ``root``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def versions() -> dict[str, str]:
    """Versions of what a run depends on, for the run's ``config.yaml``."""
    import platform

    import gymnasium
    import numpy
    import sumolib
    import torch

    import sumo_rl_drive

    return {
        "python": platform.python_version(),
        "torch": str(torch.__version__),
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "sumo_rl_drive": sumo_rl_drive.__version__,
        "sumolib": getattr(sumolib, "__version__", "1.28.0"),
        "source_digest": source_digest(),
    }
