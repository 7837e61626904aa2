# Validation grid cell (corner: dense and fast): never trained on.
name: v01-dense-fast
network:
  file: ../../networks/ring-r280-l3000-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 110, density_per_km: 25}
  passing: {speed_kmh: 150, density_per_km: 15}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [100, 120]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
