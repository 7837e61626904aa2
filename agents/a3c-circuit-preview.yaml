# The circuit experiment's agent with a map: agents/a3c-circuit.yaml plus the curvature
# preview (sumo_rl_drive/env/preview.py), the road's bends up to 300 m ahead, which the
# edge rays see only ~50 m ahead in a sweeper (docs/circuits.md, "Where they leave").
# As agents/a3c-circuit.yaml (routes/circuits.yaml): the paper's
# networks with the road-frame lateral action of agents/a3c-road-frame.yaml (a_y = 0
# follows the track's curve, the policy learns the line and the speed), trained on the
# scenario's reward (circuit-paper: 250 km/h target, track position, acceleration bands).
hidden_sizes: [500, 500]
# exploration sigma 0.1 at the start, 0.05 at the floor (the highway's 0.3 / 0.2 sends a
# car at 200 km/h off a 12 m track within seconds)
variance_offset: 0.0025
initial_variance: 0.01
gamma: 0.99
t_max: 40
lr_actor: 2.0e-4
lr_critic: 5.0e-4
rmsprop_alpha: 0.99
rmsprop_eps: 1.0e-3
entropy_beta: 1.0e-4
max_grad_norm: 40.0
value_loss_coef: 0.5
checkpoint_every: 20000
report_every: 5000
action_frame: road
# edge rays bunched ahead: +-1 deg see 200 m down a straight; the paper's fan (-90...+90
# by 20) sees ~50 m down a 12 m track, too short to brake for a hairpin from speed
# (docs/circuits.md, Training)
ray_angles_deg: [-90, -40, -15, -5, -1, 1, 5, 15, 40, 90]
# the mean curvature of 14 windows ahead, 5 m long near the car, 50 m at 300 m: braking
# from 250 km/h to a hairpin needs ~280 m at 0.85 g
curvature_preview_m: [0, 5, 10, 20, 30, 45, 60, 80, 100, 125, 150, 180, 210, 250, 300]
