# @package _global_
# The report's scale: 1000 envs x 2000 iterations, 100 traversals per scenario.
# An iteration is one PPO rollout of 24 control steps per env (docs/conventions.md, "What
# an episode is"): 4.8e7 control steps per run; a cluster job (docs/scale-out.md).
scale:
  name: paper
  num_envs: 1000
  iterations: 2000
  eval_traversals: 100
