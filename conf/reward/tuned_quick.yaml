# Reward weights tuned by lunarexp-tune: study 'quick', trial 0
# (score_rigid 0.9577, score_soft 0.8294; runs 7 and 10 of the study's database, not kept in
# the repository: its trials are docs/results/tune-quick/trials.csv, the study docs/tuning.md),
# searched over tune/quick.yaml around reward=quick; written 2026-12-15 22:42.
# Use: lunarexp reward=tuned_quick (scale=quick composes it). The best trial is the study's
# base, quick's own weights (conf/reward/quick.yaml): no sample beat them.
name: tuned_quick
weights:
  track_lin_vel: 1.0
  track_yaw_rate: 0.5
  flat_orientation: -0.2
  joint_limit_violation: -1.0
  undesired_contact: -1.0
  foot_impact_velocity: -0.6
  joint_torque: -1.0e-05
  joint_acceleration: -1.0e-07
  action_rate: -0.08
  total_power: -1.0e-06
  lin_vel_progress: 0.5
  swing_foot_depth: -10.0
  lin_vel_z: -1.0
  ang_vel_xy: -0.05
  gait_phase: 1.0
smoothing:
- joint_torque
- joint_acceleration
- action_rate
- total_power
params:
  track_lin_vel:
    sigma_sq: 0.02
  track_yaw_rate:
    sigma_sq: 0.25
  lin_vel_progress:
    overshoot_slope: 3.0
scale_by_dt: true
