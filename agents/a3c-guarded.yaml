# agents/a3c-road-frame.yaml (the shipped policy's settings) trained behind the cut-in
# guard (sumo_rl_drive/evaluation/guard.py): while the ego moves toward the other lane in
# front of a car that is alongside or would close the gap within 3 s, the guard holds it
# in its lane, and each step it does so costs the learner 2.0 times how far the guard
# corrected its action (L1, action units; a step earns at most 1). The learner never
# crashes by cutting in: instead of a rare, late collision it is charged on every unsafe
# try, right when it steers, and more the further it steers. Evaluation runs without the
# guard. A first run with a flat 1.0 per overridden step did not learn to wait (1.1 M
# steps): every try that starts a lane change is overridden alike, so the charge did not
# say which action is better. A second with the correction charge and the shipped run's
# actor learning rate (2e-4) swung as the earlier fine-tunes did (README "Fine-tuning"):
# off the road on the risky starts at 0.2 M steps, back to cutting in at 0.42 M; so the
# actor's rate is 4x lower here. Made to fine-tune the shipped policy (`train --init-from
# agents/highway-a3c.pt`), which cuts in front of 130 km/h cars at 5 of 100 starts.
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
