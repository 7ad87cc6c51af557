# @package _global_
# quick's training (every departure and its reason: conf/scale/quick.yaml) with a soil
# phase twice as long, under the report's evaluation: 100 + 100 paired traversals per run.
# The rigid twin is quick's (600 iterations: on one machine a seed fixes a training on CPU,
# so a medium rigid run's policy is the quick run's of the same seed).
#  - soil phase 1200 iterations instead of 600 (its curricula stretched to it): measured on
#    seed 0 over 100 + 100 traversals, the 600-iteration soil policy walked the slow
#    traversal 9.3 % too far (net tracking error 0.093 slow / 0.045 fast), the 1200-iteration
#    one 0.039 / 0.038, 0 falls in either (docs/quick-preset.md, "medium"). Not a uniform
#    gain: seed 1 (10 + 10 traversals) steps higher with it but tracks worse, 0.101 / 0.089
#    against 0.073 / 0.014 (docs/ablations.md, "A 1200-iteration soil phase").
# About 55 minutes for one seed's rigid and soft run alone on 2 cores.
defaults:
  - quick
scale:
  name: medium
  eval_traversals: 100
  soft_iterations: 1200
