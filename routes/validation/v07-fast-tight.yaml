# Validation grid cell (fast lanes on the tightest curves): never trained on.
name: v07-fast-tight
network:
  file: ../../networks/ring-r120-l1500-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 100, density_per_km: 12}
  passing: {speed_kmh: 140, density_per_km: 6}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [90, 110]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
