# Validation grid cell (no passing-lane traffic): never trained on.
name: v12-empty-passing
network:
  file: ../../networks/ring-r200-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 100, density_per_km: 20}
  passing: {speed_kmh: 130, density_per_km: 0}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [90, 110]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
