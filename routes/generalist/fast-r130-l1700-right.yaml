# A member of routes/generalist.yaml: the fast speed band on ring-r130-l1700, right-hand.
name: fast-r130-l1700-right
network:
  file: ../../networks/ring-r130-l1700-righthand.net.xml
  driving_side: right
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
