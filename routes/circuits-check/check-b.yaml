# Circuit check-b (networks/courses/check-b.yaml): a check course beyond the paper's held-out one,
# written after the shipped circuit policy was trained (never trained on). One 12 m track
# (two 6 m lanes in the ring's layout: p = -1 / +1 at the track edges), no other cars,
# the circuit reward (250 km/h target), tyres with mu = 1.0 (dry asphalt).
name: check-b
circuit: true
network:
  file: ../../networks/check-b-lefthand.net.xml
  driving_side: left
traffic:
  traveling: {speed_kmh: 100, density_per_km: 0}
  passing: {speed_kmh: 150, density_per_km: 0}
ego:
  start: {lane: traveling, position_m: 0, speed_kmh: 60}
  action_scale: {accel_x: 10.0, accel_y: 12.0}
  vehicle: {friction_mu: 1.0}
episode:
  length_s: 300
  step_length_s: 0.1
reward: circuit-paper
seed: 0
