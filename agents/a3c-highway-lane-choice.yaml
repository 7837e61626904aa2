# The generalist's agent: agents/a3c-highway-lane-block.yaml in the lane-choice action
# frame: the lateral action picks a lane (> +band passing, < -band traveling, between: the
# lane picked last) and the env's lane controller holds its centre, so a copy of the
# cruise rule loses nothing to small lateral errors (the shipped session-15 student, its
# weights unchanged, on v06-sparse-fast: 1990 against 1935 in the lane frame, where
# 40 % of its steps sat > 0.1 off the rule's constant lane-centre action).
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
action_frame: lane-choice
# the default band (the rule's lane-centre labels are ±0.67). 0.4 was tried (session 17):
# session 16's student, its weights unchanged, on the grid (seeds 1000): clean, 17 rows
# instead of 16, v06 1977 -> 1983, v12 1864 -> 1877, none 3 lower; but two students
# distilled in it (the recipe's two commands, lateral weight 4 and 1) missed v06 by
# 16-19, and the first crashed once in v12, where the recipe's in 0.25 missed v06 by 4
lane_choice_band: 0.25
# the lane block: per lane (traveling, passing) the nearest car ahead and behind, the car
# slots sorted by lane (sumo_rl_drive/env/observation.py); offline, on 45k states of the
# cruise teacher, it cut the fit's wrong-lane share on held-out episodes from 9.6 % to 6.7 %
# (agents/generalist-attempts/lane-block/lane_block_fit.py)
lane_neighbours: true
# 8 windows, 10-15 m long near the car, 70 m at 300 m (agents/a3c-highway-preview.yaml)
curvature_preview_m: [0, 10, 25, 50, 80, 120, 170, 230, 300]
