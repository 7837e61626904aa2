# The generalist's agent in the lane frame: agents/a3c-highway-preview.yaml (paper
# networks, road-frame observation with the curvature preview, edge-margin training
# reward) with action_frame: lane. The lateral action is the track position to steer
# to (p: -1/+1 at the traveling/passing-side edge, a_y = ±1 where the car's side meets
# the edge); the env's lane controller (v²·κ plus a PD, the keep-lane rule's gains)
# turns it into the lateral acceleration. In the road frame a student of the cruise
# rule drifted off the road after small lateral errors (an RMS error of ~0.45 m/s²
# integrates into metres); here an error in the action is an offset of the line held,
# ~2.6 m per action unit.
#
# RMSprop's epsilon is 1e-3 instead of 0.1 and sigma starts at 0.3 (see
# agents/a3c-road-frame.yaml for both measurements).
hidden_sizes: [500, 500]
variance_offset: 0.04
initial_variance: 0.09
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
training_reward: highway-edge-margin
action_frame: lane
# 8 windows, 10-15 m long near the car, 70 m at 300 m (agents/a3c-highway-preview.yaml)
curvature_preview_m: [0, 10, 25, 50, 80, 120, 170, 230, 300]
