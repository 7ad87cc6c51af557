# @package _global_
# One machine, 2 cores: a rigid run that trots in 10-15 minutes, a soil phase from it.
# Every departure from the report and its measured reason: docs/quick-preset.md.
defaults:
  - override /physics: fast
  - override /reward: tuned_quick
scale:
  name: quick
  num_envs: 256
  iterations: 600
  eval_traversals: 10
  eval_duration_scale: 1.0
  transfer_iteration: 600
curriculum:
  soft_count: from_zero
ppo:
  actor_hidden_dims: [256, 128, 64]
  critic_hidden_dims: [256, 128, 64]
  init_std: 0.5
env:
  policy_sees_base_linvel: true
  command_ramp_s: 1.0
  cmd_speed_max_m_s: 0.5
  cmd_speed_share: 0.5
  cmd_speed_soil_only: true
  cmd_vx_range: [-0.5, 0.5]
  cmd_vy_range: [-0.5, 0.5]
  cmd_yaw_rate_range: [-0.5, 0.5]
