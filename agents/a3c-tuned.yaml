# A3C with the paper's networks, trained on the paper's reward plus an edge-margin term
# (like agents/a3c-edge-margin.yaml) and with faster learning rates: the critic at 10x
# the paper's (5e-4) so that V catches up with returns of ~50-100, the actor at 2x.
# Evaluation still scores with the scenario's reward (highway-paper).
hidden_sizes: [500, 500]
variance_offset: 0.04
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
