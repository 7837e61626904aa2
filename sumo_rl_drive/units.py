"""Unit conversions used across the package (SI inside, km/h at the edges)."""

from __future__ import annotations

KMH_PER_MS = 3.6
"""km/h in one m/s: ``speed_kmh = speed_ms * KMH_PER_MS``, ``speed_ms = speed_kmh / KMH_PER_MS``."""

MS_PER_KMH = 1 / KMH_PER_MS
"""m/s in one km/h (``speed_ms = speed_kmh * MS_PER_KMH``)."""
