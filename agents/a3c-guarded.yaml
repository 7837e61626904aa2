# agents/a3c-road-frame.yaml (the shipped policy's settings) trained behind the cut-in
# guard (sumo_rl_drive/policies/guard.py): while the ego moves toward the other lane in
# front of a car that is alongside or would close the gap within 3 s, the guard holds it
# in its lane, and each step it does so costs the learner 2.0 times how far the guard
# corrected its action (L1, action units; a step earns at most 1). Made to fine-tune the
# shipped policy (`train --init-from`), which cuts in front of 130 km/h cars at starts.
# It did not work (README "Fine-tuning"): 0.73 M steps without a change on the risky
# starts. Nor did a flat 1.0 per overridden step (1.1 M steps; every try that starts a
# lane change is overridden alike, so it does not say which action is better), nor the
# correction charge with the shipped run's actor rate 2e-4 (0.5 M steps; it swung off
# the road and back, as the earlier fine-tunes did); hence the 4x lower actor rate here.
# What helped instead is `sumo-rl-drive distil` (README "Distilling the guard").
hidden_sizes: [500, 500]
variance_offset: 0.04
initial_variance: 0.09
gamma: 0.99
t_max: 40
lr_actor: 5.0e-5
lr_critic: 5.0e-4
rmsprop_alpha: 0.99
rmsprop_eps: 1.0e-3
entropy_beta: 1.0e-4
max_grad_norm: 40.0
value_loss_coef: 0.5
checkpoint_every: 20000
report_every: 5000
training_reward: highway-edge-margin
training_guard_penalty: 2.0
action_frame: road
