#!/usr/bin/env bash
# Evaluate the shipped policy (alone and behind the cut-in guard) and the three baselines
# on every evaluation scenario (10 episodes each, seeds 1000-1009, which no training run
# used), then print the table.
# Usage: scripts/evaluate_all.sh [CHECKPOINT] [OUT_DIR]
set -euo pipefail
ckpt=${1:-agents/highway-a3c.pt}
out=${2:-runs/evaluation}
for scenario in highway highway-sparse highway-dense highway-righthand; do
  for policy in a3c a3c+guard sumo keep-lane random; do
    extra=()
    [ "$policy" = a3c+guard ] && extra=(--guard)
    [ "${policy%+guard}" = a3c ] && extra+=(--checkpoint "$ckpt")
    sumo-rl-drive evaluate --policy "${policy%+guard}" "${extra[@]}" \
      --scenario "routes/$scenario.yaml" --episodes 10 --seed 1000 \
      --out "$out/$scenario/${policy/+/-}" > /dev/null
  done
done
python scripts/results_table.py "$out"
