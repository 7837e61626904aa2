#!/usr/bin/env bash
# Evaluate the shipped policy and the three baselines on every shipped scenario
# (10 episodes each, seeds 1000-1009, which no training run used), then print the table.
# Usage: scripts/evaluate_all.sh [CHECKPOINT] [OUT_DIR]
set -euo pipefail
ckpt=${1:-agents/highway-a3c.pt}
out=${2:-runs/evaluation}
for scenario in highway highway-sparse highway-dense highway-righthand; do
  for policy in a3c sumo keep-lane random; do
    extra=()
    [ "$policy" = a3c ] && extra=(--checkpoint "$ckpt")
    sumo-rl-drive evaluate --policy "$policy" "${extra[@]}" --scenario "routes/$scenario.yaml" \
      --episodes 10 --seed 1000 --out "$out/$scenario/$policy" > /dev/null
  done
done
python scripts/results_table.py "$out"
