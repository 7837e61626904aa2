# docs/grad-clip-study: agents/a3c-road-frame.yaml with max_grad_norm 1000 instead of 40 (nothing else changed)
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
# RMSprop's epsilon is 1e-3 instead of 0.1: after 1.2 M steps with 0.1 the gradient RMS
# of the 500x500 layer had a median of 5e-3, so 0.1 (added outside the root) shrank its
# steps ~20x. With 1e-3, 300 k steps gave 16.8 s mean episodes against 9.8 s with 0.1.
hidden_sizes: [500, 500]
variance_offset: 0.04
initial_variance: 0.09      # sigma 0.3 at the start instead of 0.86 (see above)
gamma: 0.99
t_max: 40
lr_actor: 2.0e-4
lr_critic: 5.0e-4
rmsprop_alpha: 0.99
rmsprop_eps: 1.0e-3           # see above
entropy_beta: 1.0e-4
max_grad_norm: 1000
value_loss_coef: 0.5
checkpoint_every: 20000
report_every: 5000
training_reward: highway-edge-margin
action_frame: road
