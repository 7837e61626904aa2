# Validation grid cell (heavy and fast passing lane): never trained on.
name: v11-heavy-fast-passing
network:
  file: ../../networks/ring-r200-l2400-righthand.net.xml
  driving_side: right
traffic:
  traveling: {speed_kmh: 80, density_per_km: 8}
  passing: {speed_kmh: 150, density_per_km: 18}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [70, 90]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
