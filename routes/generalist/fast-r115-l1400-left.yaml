# A member of routes/generalist-wide.yaml: the fast speed band on ring-r115-l1400, left-hand (a
# radius just outside the validation grid's 120-280 m, so its cells lie inside the range).
name: fast-r115-l1400-left
network:
  file: ../../networks/ring-r115-l1400-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: [95, 110], density_per_km: [0, 26]}
  passing: {speed_kmh: [125, 150], density_per_km: [0, 20]}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [85, 120]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 40
  step_length_s: 0.1
reward: highway-paper
seed: 0
