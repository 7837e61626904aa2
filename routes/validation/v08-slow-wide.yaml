# Validation grid cell (slow lanes on wide curves): never trained on.
name: v08-slow-wide
network:
  file: ../../networks/ring-r280-l3000-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 70, density_per_km: 12}
  passing: {speed_kmh: 110, density_per_km: 8}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [60, 80]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
