# Validation grid cell (no traveling-lane traffic): never trained on.
name: v13-empty-traveling
network:
  file: ../../networks/ring-r280-l3000-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 90, density_per_km: 0}
  passing: {speed_kmh: 120, density_per_km: 12}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [80, 100]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
