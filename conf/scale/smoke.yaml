# @package _global_
# CI-sized: one run's train + evaluate in well under a minute on 2 cores. Proves the
# pipeline, learns nothing. Evaluation keeps the report's speeds but a tenth of the
# duration (1 m instead of 10 m).
scale:
  name: smoke
  num_envs: 8
  iterations: 4
  eval_traversals: 2
  eval_duration_scale: 0.1
ppo:
  num_steps_per_env: 8
  actor_hidden_dims: [64, 64]
  critic_hidden_dims: [64, 64]
