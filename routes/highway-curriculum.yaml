# A training curriculum for the default highway (routes/highway.yaml): the same ring,
# speeds and ego, with 30 s episodes and up to twice the passing-lane traffic. A policy
# that moves to the passing lane once, at the start, makes one lane-change decision per
# episode: 30 s instead of 200 s episodes give ~7x more of them per training hour, and a
# denser passing lane more of the starts with a 130 km/h car closing from behind.
# Evaluate on routes/highway.yaml (200 s), not on this file.
name: highway-curriculum
network:
  file: ../networks/ring-r200-lefthand.net.xml   # relative to this file
  driving_side: left
traffic:
  traveling: {speed_kmh: 90, density_per_km: [8, 20]}    # cars per km of lane
  passing: {speed_kmh: 130, density_per_km: [3, 14]}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [80, 110]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}              # [m/s²] at action ±1
  vehicle: {}                                             # VehicleParams overrides
episode:
  length_s: 30
  step_length_s: 0.1
reward: highway-paper
seed: 0
