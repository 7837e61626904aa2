# Validation grid cell (no traffic at all): never trained on.
name: v04-empty-road
network:
  file: ../../networks/ring-r120-l3000-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 80, density_per_km: 0}
  passing: {speed_kmh: 120, density_per_km: 0}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [70, 90]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
