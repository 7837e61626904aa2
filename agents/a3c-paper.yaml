# A3C as in the paper's appendix (Table 2). Fields the paper does not give are marked
# "chosen here"; every field is documented in sumo_rl_drive/a3c/config.py (AgentConfig).
hidden_sizes: [500, 500]   # input -> 500 -> 500 -> output, ReLU, separate actor and critic
variance_offset: 0.04      # added to softplus(.) for the action variance
initial_variance: null     # chosen here: the fresh policy's variance is softplus(0) + 0.04
gamma: 0.99                # discount rate
t_max: 40                  # steps per rollout before an update
lr_actor: 1.0e-4           # SharedRMSProp learning rate of the actor
lr_critic: 5.0e-5          # SharedRMSProp learning rate of the critic
rmsprop_alpha: 0.99        # chosen here: RMSProp smoothing of the squared gradient
rmsprop_eps: 0.1           # chosen here: RMSProp epsilon (A3C reference setups)
entropy_beta: 1.0e-4       # chosen here: entropy bonus weight
max_grad_norm: 40.0        # chosen here: gradient clipping (global L2 norm)
value_loss_coef: 0.5       # chosen here: 0.5 * (R - V)^2, i.e. the paper's critic update
checkpoint_every: 20000    # global steps between checkpoints (~15-30 s of training here)
report_every: 5000         # global steps between progress.csv rows
training_reward: null      # train on the scenario's reward (highway-paper)
training_guard_penalty: null  # chosen here: no cut-in guard while training
obs_normalization: false   # chosen here: the env's fixed observation scaling only
action_frame: vehicle      # the paper's: a_y is the lateral acceleration in the car's frame
lane_choice_band: 0.25     # lane-choice frame only: an a_y within ±this keeps the lane picked last
ray_angles_deg: null       # the paper's 10 edge rays, -90...+90 deg by 20 (a list: others)
curvature_preview_m: null  # no map: the road's curvature ahead is not observed (a list of window edges [m]: sumo_rl_drive/env/preview.py)
lane_neighbours: false     # the ten car slots only, ordered by distance (true: also per lane the nearest car ahead and behind)
