# Validation grid cell (the paper's traffic, tight curves, long ring): never trained on.
name: v09-tight-long
network:
  file: ../../networks/ring-r120-l3000-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 90, density_per_km: 10}
  passing: {speed_kmh: 130, density_per_km: 5}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [80, 100]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
