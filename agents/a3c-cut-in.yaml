# agents/a3c-road-frame.yaml trained on the highway-cut-in reward: the edge-margin reward
# times a term that falls as the ego moves sideways toward a car that would reach it from
# behind within 3 s (see sumo_rl_drive/reward/presets.py). Made to
# fine-tune the shipped road-frame policy (`train --init-from agents/highway-a3c.pt`), which
# moves to the passing lane at the start of every episode, also right in front of a
# 130 km/h car: its risk term sees that car only once they are side by side, and its
# exploration (sigma at the 0.2 floor) never tries waiting.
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
training_reward: highway-cut-in
action_frame: road
