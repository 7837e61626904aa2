# The paper's highway-cruising setting: a 1770 m two-lane ring, left-hand traffic,
# 90 km/h cars in the traveling lane and 130 km/h cars in the passing lane, no lane
# changes by background cars. Densities are drawn per episode from the ranges, so that
# the policy is "trained under some situations".
name: highway
network:
  file: ../networks/ring-r200-lefthand.net.xml   # relative to this file
  driving_side: left
traffic:
  traveling: {speed_kmh: 90, density_per_km: [8, 16]}    # cars per km of lane
  passing: {speed_kmh: 130, density_per_km: [3, 8]}
ego:
  start: {lane: traveling, position_m: random, speed_kmh: [80, 110]}
  action_scale: {accel_x: 3.0, accel_y: 6.0}              # [m/s²] at action ±1
  vehicle: {}                                             # VehicleParams overrides
episode:
  length_s: 200
  step_length_s: 0.1
reward: highway-paper
seed: 0
