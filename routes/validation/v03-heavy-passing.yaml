# Validation grid cell (corner: heavy passing lane (the default ring)): never trained on.
name: v03-heavy-passing
network:
  file: ../../networks/ring-r200-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 90, density_per_km: 15}
  passing: {speed_kmh: 130, density_per_km: 20}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [80, 100]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
