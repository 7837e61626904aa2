# Validation grid cell (corner: sparse and fast): never trained on.
name: v06-sparse-fast
network:
  file: ../../networks/ring-r280-l1800-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 110, density_per_km: 3}
  passing: {speed_kmh: 150, density_per_km: 2}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [100, 120]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
