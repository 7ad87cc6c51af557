# @package _global_
# quick's training with a soil phase twice as long (1200 iterations) under the report's
# evaluation, 100 + 100 traversals; measured reasons: docs/quick-preset.md, "medium".
defaults:
  - quick
scale:
  name: medium
  eval_traversals: 100
  soft_iterations: 1200
