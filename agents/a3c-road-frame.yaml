# agents/a3c-tuned.yaml (paper networks, edge-margin training reward, actor lr 2e-4,
# critic lr 5e-4) with the lateral action in the road's frame: the env adds the road's
# centripetal acceleration v²·κ to a_y, so a_y = 0 follows the curve and the policy
# learns corrections to the lane instead of the curve itself. With the paper's
# vehicle frame, a_y = 0 leaves the 200 m curves within ~1.5 s; in the road frame it
# stays on the road for 8-20 s. Evaluation builds the env with the checkpoint's frame
# and scores with the scenario's reward (highway-paper).
# The fresh policy explores with sigma 0.3 instead of 0.86: with mean 0 and sigma 0.86
# the car leaves the road after 2.8 s on average (8 episodes, road frame), with 0.3
# after 6.3 s, so the first episodes see more of the road.
hidden_sizes: [500, 500]
variance_offset: 0.04
initial_variance: 0.09      # sigma 0.3 at the start instead of 0.86 (see above)
gamma: 0.99
t_max: 40
lr_actor: 2.0e-4
lr_critic: 5.0e-4
rmsprop_alpha: 0.99
rmsprop_eps: 0.1
entropy_beta: 1.0e-4
max_grad_norm: 40.0
value_loss_coef: 0.5
checkpoint_every: 20000
report_every: 5000
training_reward: highway-edge-margin
action_frame: road
