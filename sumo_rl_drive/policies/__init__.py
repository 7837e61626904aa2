"""Policies that are not learned by A3C here, and the env a trained policy drives in.

- :mod:`~sumo_rl_drive.policies.keep_lane`: lane keeping with IDM car following (the
  ``keep-lane`` baseline, and the guard's "hold the lane").
- :mod:`~sumo_rl_drive.policies.guard`: the cut-in guard, a rule between a policy and the
  env, and :class:`~sumo_rl_drive.policies.guard.GuardedTraining`, the same in training.
- :mod:`~sumo_rl_drive.policies.trained`: the env for a checkpoint's policy.

Evaluation, distillation and training import these; they import none of those.
"""
