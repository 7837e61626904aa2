"""The study's table from its run folders: ``python summarize.py LATE_STEP RUN ...``.

Per run: training episodes after global step LATE_STEP (mean return, mean length, share
ending in a collision), the median gradient norms before clipping (``learner.csv``), and
the evaluation of the final weights (``RUN/eval``: ``sumo-rl-drive evaluate --policy a3c
--checkpoint RUN/checkpoint.pt --episodes 20 --seed 1000 --out RUN/eval``).
"""

import sys
from pathlib import Path

import pandas as pd


def row(run: Path, late_step: int) -> dict[str, object]:
    episodes = pd.read_csv(run / "episodes.csv")
    late = episodes[episodes.global_step > late_step]
    learner = pd.read_csv(run / "learner.csv")
    ev = pd.read_csv(run / "eval" / "summary.csv").iloc[0]
    return {
        "run": run.name,
        "train return": round(late["return"].mean(), 1),
        "train episode s": round(late.sim_time_s.mean(), 1),
        "train collision share": round((late.end == "collision").mean(), 3),
        "actor grad norm": round(learner.actor_grad_norm.median()),
        "critic grad norm": round(learner.critic_grad_norm.median()),
        "eval return": round(ev.return_mean, 1),
        "eval episode s": round(ev.sim_time_s_mean, 1),
        "eval collisions": round(ev.collisions_mean * ev.episodes),
        "eval off-road": round(ev.offroad_mean * ev.episodes),
    }


if __name__ == "__main__":
    late_step = int(sys.argv[1])
    rows = [row(Path(r), late_step) for r in sys.argv[2:]]
    print("| " + " | ".join(rows[0]) + " |")
    print("|" + "---|" * len(rows[0]))
    for r in rows:
        print("| " + " | ".join(str(v) for v in r.values()) + " |")
