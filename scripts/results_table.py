"""Print the evaluation table (markdown) from scripts/evaluate_all.sh's output folder.

A row is named by its policy, and by its folder too when that is not the policy's name
(``a3c-rl-only/`` holding an evaluation of another checkpoint: ``a3c (a3c-rl-only)``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

COLUMNS = [
    ("return", "return", 0),
    ("collisions_per_1000s", "coll./1000 s", 2),
    ("offroad", "off-road", 1),
    ("sim_time_s", "episode s", 1),
    ("mean_speed_kmh", "km/h", 1),
    ("traveling_lane_share", "trav. lane", 2),
    ("lane_changes", "lane ch.", 1),
    ("overtakes", "overtakes", 1),
    ("lane_change_gap_m", "gap at change m", 1),
    ("mean_abs_jerk", "jerk m/s³", 2),
]


def main(root: Path) -> None:
    head = "| scenario | policy | " + " | ".join(c[1] for c in COLUMNS) + " |"
    print(head)
    print("|" + "---|" * (len(COLUMNS) + 2))
    for summary in sorted(root.glob("*/*/summary.csv")):
        row = pd.read_csv(summary).iloc[0]
        cells = []
        for col, _, digits in COLUMNS:
            mean, std = row[f"{col}_mean"], row[f"{col}_std"]
            cells.append("–" if pd.isna(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}")
        label, folder = row["policy"], summary.parent.name
        if folder != label.replace("+", "-"):  # e.g. another checkpoint's a3c evaluation
            label = f"{label} ({folder})"
        print(f"| {summary.parent.parent.name} | {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/evaluation"))
