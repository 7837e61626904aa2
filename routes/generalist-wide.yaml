# routes/generalist.yaml's ten members plus six on rings just outside the validation
# grid's radii (115 and 290 m; 1.4-3.1 km): every grid cell's radius and length then lies
# inside the training range instead of at or past its edge (the shipped generalist's
# misses, v02, v06 and v09, and its two rows met by a hair, v10 and v14, are all on the
# grid's 120 m and 280 m rings).
name: generalist-wide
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
  - generalist/slow-r115-l1400-right.yaml
  - generalist/fast-r115-l1400-left.yaml
  - generalist/mid-r115-l3100-right.yaml
  - generalist/fast-r290-l2000-right.yaml
  - generalist/mid-r290-l2000-left.yaml
  - generalist/slow-r290-l3100-left.yaml
seed: 0
