# Validation grid cell (corner: sparse and slow): never trained on.
name: v02-sparse-slow
network:
  file: ../../networks/ring-r120-l1500-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 60, density_per_km: 2}
  passing: {speed_kmh: 100, density_per_km: 1}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [50, 70]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
