"""The background cars' size and driver constants, and SUMO's front-bumper convention.

SUMO places and reports a vehicle by its front bumper; the env, the footprints and the
reports work with body centres. :func:`centre_of` and :func:`front_of` are the only
places that shift between the two.
"""

from __future__ import annotations

import math

CAR_LENGTH_M = 5.0  # background car length [m] (SUMO's passenger default)
CAR_WIDTH_M = 1.8  # background car width [m] (SUMO's passenger default)
CAR_MIN_GAP_M = 2.5  # Krauss minimum gap to the leader [m]
CAR_TAU_S = 1.0  # Krauss desired headway [s]


def centre_of(
    x: float, y: float, heading: float, length: float = CAR_LENGTH_M
) -> tuple[float, float]:
    """The body centre of a vehicle whose front bumper is at ``(x, y)`` [m]."""
    return x - length / 2 * math.cos(heading), y - length / 2 * math.sin(heading)


def front_of(
    x: float, y: float, heading: float, length: float = CAR_LENGTH_M
) -> tuple[float, float]:
    """The front bumper of a vehicle whose body centre is at ``(x, y)`` [m]."""
    return x + length / 2 * math.cos(heading), y + length / 2 * math.sin(heading)
