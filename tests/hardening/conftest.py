"""Fixtures of the hardening tests."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    """A file where the commands expect a folder."""
    path = tmp_path / "a-file"
    path.write_text("keep me\n", encoding="utf-8")
    return path
