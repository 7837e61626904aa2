"""plot_reward writes a PNG atomically."""

from __future__ import annotations

from pathlib import Path

import pytest

from sumo_rl_drive.reward.plot import item_range, plot_reward
from sumo_rl_drive.reward.spec import load_reward

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["highway-paper", "circuit-paper"])
def test_plot_writes_png(tmp_path: Path, name: str) -> None:
    out = tmp_path / "sub" / f"{name}.png"
    result = plot_reward(load_reward(name), out)
    assert result == out
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]  # no temp file left


def test_plot_overwrites(tmp_path: Path) -> None:
    out = tmp_path / "r.png"
    out.write_bytes(b"old")
    plot_reward(load_reward("highway-paper"), out)
    assert out.read_bytes().startswith(PNG_MAGIC)


def test_item_ranges() -> None:
    highway = load_reward("highway-paper").terms
    assert item_range(highway[0]) == (0.0, 160.0)  # speed, nominal range covers 110
    assert item_range(highway[1]) == (-1.2, 1.2)  # lane offset
    lo, hi = item_range(highway[2])  # accel_x band ±1, α 30: ±(1 + 3·√30) ≈ ±17.4
    assert lo == pytest.approx(-hi) and 15.0 < hi < 20.0
    assert item_range(highway[4])[0] == 0.0  # risk is non-negative
    circuit = load_reward("circuit-paper").terms
    assert item_range(circuit[0])[1] > 250.0  # widened to show the 250 km/h target
    assert 50.0 < item_range(circuit[3])[1] < 56.0  # accel_y band ±40, α 20
