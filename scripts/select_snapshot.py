"""Pick the best of a run's checkpoint snapshots on validation episodes.

Usage: python scripts/select_snapshot.py OUT_DIR SNAPSHOT.pt [SNAPSHOT.pt ...]

Each snapshot is evaluated (``sumo-rl-drive evaluate``, mean action) on
``routes/highway.yaml`` for 5 episodes with seeds 500-504, which neither training nor
the final evaluation (seeds 1000-1009) uses; prints one line per snapshot, best last
(by mean return), and writes ``OUT_DIR/selection.csv``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

SCENARIO = "routes/highway.yaml"
EPISODES, SEED = 5, 500


def main(out: Path, snapshots: list[Path]) -> None:
    rows = []
    for snap in snapshots:
        folder = out / snap.stem
        if not (folder / "summary.csv").is_file():
            subprocess.run(
                ["sumo-rl-drive", "evaluate", "--policy", "a3c", "--checkpoint", str(snap),
                 "--scenario", SCENARIO, "--episodes", str(EPISODES), "--seed", str(SEED),
                 "--out", str(folder)],
                check=True, stdout=subprocess.DEVNULL,
            )  # fmt: skip
        s = pd.read_csv(folder / "summary.csv").iloc[0]
        rows.append(
            {
                "snapshot": str(snap),
                "return": s["return_mean"],
                "episode_s": s["sim_time_s_mean"],
                "offroad": s["offroad_mean"],
                "collisions_per_1000s": s["collisions_per_1000s_mean"],
                "km_h": s["mean_speed_kmh_mean"],
                "overtakes": s["overtakes_mean"],
            }
        )
    table = pd.DataFrame(rows).sort_values("return")
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "selection.csv", index=False)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.1f}"))


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]])
