# A member of routes/generalist-wide.yaml: the mid speed band on ring-r290-l2000, left-hand (a
# radius just outside the validation grid's 120-280 m, so its cells lie inside the range).
name: mid-r290-l2000-left
network:
  file: ../../networks/ring-r290-l2000-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: [80, 95], density_per_km: [0, 29]}
  passing: {speed_kmh: [110, 140], density_per_km: [0, 20]}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [70, 105]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}
  vehicle: {}
episode:
  length_s: 40
  step_length_s: 0.1
reward: highway-paper
seed: 0
