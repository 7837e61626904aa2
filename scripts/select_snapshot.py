"""Pick the best of a run's checkpoint snapshots on validation episodes.

Usage: python scripts/select_snapshot.py OUT_DIR SNAPSHOT.pt [SNAPSHOT.pt ...]

Each snapshot is evaluated (``sumo-rl-drive evaluate``, mean action) on
``routes/highway.yaml`` for 5 episodes with seeds 500-504, and for 100 episode starts of
10 s with seeds 2000-2099 (the lane change out of the traveling lane, where the policies
crash most); neither training nor the final evaluation (seeds 1000-1009) uses these
seeds. Prints one line per snapshot, best last (fewest collisions, then mean return),
and writes ``OUT_DIR/selection.csv``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

SCENARIO = "routes/highway.yaml"
EPISODES, SEED = 5, 500
STARTS, START_SEED, START_S = 100, 2000, 10.0


def _evaluate(snap: Path, folder: Path, episodes: int, seed: int, *extra: str) -> pd.Series:
    """The summary row of one evaluation (run unless ``folder`` already holds it)."""
    if not (folder / "summary.csv").is_file():
        subprocess.run(
            ["sumo-rl-drive", "evaluate", "--policy", "a3c", "--checkpoint", str(snap),
             "--scenario", SCENARIO, "--episodes", str(episodes), "--seed", str(seed),
             "--out", str(folder), *extra],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
    return pd.read_csv(folder / "summary.csv").iloc[0]


def main(out: Path, snapshots: list[Path]) -> None:
    rows = []
    for snap in snapshots:
        s = _evaluate(snap, out / snap.stem, EPISODES, SEED)
        starts = _evaluate(
            snap, out / f"{snap.stem}-starts", STARTS, START_SEED, "--length-s", str(START_S)
        )
        rows.append(
            {
                "snapshot": str(snap),
                "return": s["return_mean"],
                "episode_s": s["sim_time_s_mean"],
                "offroad": s["offroad_mean"],
                "collisions_per_1000s": s["collisions_per_1000s_mean"],
                "km_h": s["mean_speed_kmh_mean"],
                "overtakes": s["overtakes_mean"],
                "start_collisions": round(starts["collisions_mean"] * STARTS),
                "start_offroad": round(starts["offroad_mean"] * STARTS),
            }
        )
    table = pd.DataFrame(rows)
    table["crashes"] = table["start_collisions"] + table["start_offroad"]
    table = table.sort_values(["crashes", "return"], ascending=[False, True])
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "selection.csv", index=False)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.1f}"))


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]])
