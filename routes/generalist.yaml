# The generalist driver's training distribution (a scenario set, README "Scenario sets"):
# ten members, one per network and driving side (five rings, radius 130-270 m, 1.7-2.9 km,
# none of them in routes/validation/), each with one speed band (slow: traveling 60-80,
# passing 100-125 km/h; mid: 80-95 / 110-140; fast: 95-110 / 125-150) and densities drawn
# per episode from 0 up to what fits (traveling <= 30, passing <= 20 /km). Episodes are
# 40 s: many starts and lane-change decisions per training hour.
name: generalist
members:
  - generalist/slow-r130-l1700-left.yaml
  - generalist/fast-r130-l1700-right.yaml
  - generalist/mid-r160-l2600-left.yaml
  - generalist/slow-r160-l2600-right.yaml
  - generalist/mid-r200-left.yaml
  - generalist/fast-r200-right.yaml
  - generalist/fast-r240-l2200-left.yaml
  - generalist/mid-r240-l2200-right.yaml
  - generalist/slow-r270-l2900-left.yaml
  - generalist/mid-r270-l2900-right.yaml
seed: 0
