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
