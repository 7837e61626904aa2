"""Named reward presets of the paper (paper §4.2), in the inline scenario-file shape.

Each preset is exactly what a scenario file may hold under ``reward:``, so a user can copy
one and edit it. Items: ``speed_kmh`` [km/h], ``lane_offset`` p [1], ``accel_x`` and
``accel_y`` actor outputs [m/s²], ``risk`` [1] (see :mod:`sumo_rl_drive.reward.items`).
"""

from __future__ import annotations

from typing import Any

HIGHWAY_PAPER: dict[str, Any] = {
    "gamma": 0.99,
    "terms": [
        {
            "item": "speed_kmh",
            "function": "asymmetric_target",
            "params": {"o": 110.0, "alpha_below": 2000.0, "alpha_above": 1000.0},
        },
        {
            "item": "lane_offset",
            "function": "two_targets",
            "params": {
                "o1": -0.5,
                "o2": 0.5,
                "alphas": (0.05, 0.04, 0.04, 0.05),
                "k1": 0.95,
                "k2": 0.9,
            },
        },
        {
            "item": "accel_x",
            "function": "band",
            "params": {"tau_low": -1.0, "tau_high": 1.0, "alpha_low": 30.0, "alpha_high": 30.0},
        },
        {
            "item": "accel_y",
            "function": "band",
            "params": {"tau_low": -5.0, "tau_high": 5.0, "alpha_low": 30.0, "alpha_high": 30.0},
        },
        {"item": "risk", "function": "target", "params": {"o": 0.0, "alpha": 0.1}},
    ],
}
"""Highway cruising: 110 km/h in the traveling lane (p = -0.5), gentle actions, low risk."""

CIRCUIT_PAPER: dict[str, Any] = {
    "gamma": 0.99,
    "terms": [
        {"item": "speed_kmh", "function": "target", "params": {"o": 250.0, "alpha": 20000.0}},
        {
            "item": "lane_offset",
            "function": "band",
            "params": {"tau_low": -0.5, "tau_high": 0.5, "alpha_low": 0.2, "alpha_high": 0.2},
        },
        {
            "item": "accel_x",
            "function": "band",
            "params": {"tau_low": -30.0, "tau_high": 10.0, "alpha_low": 20.0, "alpha_high": 20.0},
        },
        {
            "item": "accel_y",
            "function": "band",
            "params": {"tau_low": -40.0, "tau_high": 40.0, "alpha_low": 20.0, "alpha_high": 20.0},
        },
    ],
}
"""Circuit driving (no other cars, so no risk term): 250 km/h, near the centre line."""

HIGHWAY_EDGE_MARGIN: dict[str, Any] = {
    "gamma": 0.99,
    "terms": [
        *HIGHWAY_PAPER["terms"],
        {
            "item": "edge_margin_m",
            "function": "lower_threshold",
            "params": {"tau": 0.5, "alpha": 0.05},
        },
    ],
}
"""The highway preset plus a term that keeps the footprint 0.5 m from the road edges.

Not in the paper. With the terminal rule ``r_tmp / (1 - γ)``, leaving the road (the
footprint crossing an edge, p ≈ ±0.74) otherwise ends the episode with e1 ≈ 0.3, i.e. a
terminal reward of ~30: a cheap way out. Here e5 = exp(-0.25/0.05) ≈ 0.007 at the edge.
"""

HIGHWAY_CUT_IN: dict[str, Any] = {
    "gamma": 0.99,
    "terms": [
        *HIGHWAY_EDGE_MARGIN["terms"],
        {
            "item": "rear_closing_lateral_m",
            "function": "lower_threshold",
            "params": {"tau": 3.3, "alpha": 1.0},
        },
    ],
}
"""The edge-margin preset plus a term against cutting in front of faster cars.

Not in the paper. Its risk term hardly sees a 130 km/h car 13 m behind in the lane the
ego moves to until they are side by side (exp(-(13²/400 + 2.5²/3)) = 0.08 at 2.5 m),
and the policy, at its variance floor (σ 0.2), never tries waiting. Here a car that
would reach the ego within 3 s gives e = exp(-(3.3 - |y|)²/1) once it is less than
3.3 m to the side: 0.91 half a metre into the lane change, 0.53 at one metre, 0.18 at
1.5 m. It falls with each step toward that car's lane, so the lateral action itself
moves it (a rear-TTC term, as first tried, only switches on).
"""

PRESETS: dict[str, dict[str, Any]] = {
    "highway-paper": HIGHWAY_PAPER,
    "circuit-paper": CIRCUIT_PAPER,
    "highway-edge-margin": HIGHWAY_EDGE_MARGIN,
    "highway-cut-in": HIGHWAY_CUT_IN,
}
"""Every preset by the name a scenario file uses (``reward: highway-paper``)."""
