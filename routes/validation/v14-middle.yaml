# Validation grid cell (the middle of the grid): never trained on.
name: v14-middle
network:
  file: ../../networks/ring-r120-l1500-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 85, density_per_km: 16}
  passing: {speed_kmh: 125, density_per_km: 8}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [75, 95]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
