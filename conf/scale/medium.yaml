# @package _global_
# quick's training (every departure and its reason: conf/scale/quick.yaml) under the
# report's evaluation: 100 + 100 paired traversals per run. 28 minutes for a rigid and a
# soft run of one seed alone on 2 cores (docs/quick-preset.md, "medium"). On one machine a
# seed fixes the training on CPU and no training key differs from quick's, so a medium run's
# policy is the quick run's of the same seed; what it adds is the evaluation's sample size.
defaults:
  - quick
scale:
  name: medium
  eval_traversals: 100
