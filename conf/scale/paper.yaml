# @package _global_
# The report's scale: 1000 envs x 2000 iterations, 100 traversals per scenario.
# ~2e9 control steps (~1e12 substeps for soft); a cluster job (see README, "Scale-out").
scale:
  name: paper
  num_envs: 1000
  iterations: 2000
  eval_traversals: 100
