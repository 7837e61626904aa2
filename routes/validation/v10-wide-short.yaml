# Validation grid cell (busy traveling lane, wide curves): never trained on.
name: v10-wide-short
network:
  file: ../../networks/ring-r280-l1800-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 80, density_per_km: 20}
  passing: {speed_kmh: 120, density_per_km: 10}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [70, 90]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
