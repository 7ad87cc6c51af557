# Report's reward table. Tracking kernels exp(-|e|^2 / 0.25) (the table's "exp{-(e^2)}/0.25"
# read so: docs/conventions.md, "Tracking width"). Terms: lunarexp/rewards/terms.py.
name: report
weights:
  track_lin_vel: 1.0
  track_yaw_rate: 0.5
  flat_orientation: -0.2
  joint_limit_violation: -1.0
  undesired_contact: -1.0
  foot_impact_velocity: -0.6
  joint_torque: -1.0e-5
  joint_acceleration: -1.0e-7
  action_rate: -0.08
  total_power: -1.0e-6
smoothing: [joint_torque, joint_acceleration, action_rate, total_power]
params:
  track_lin_vel: {sigma_sq: 0.25}
  track_yaw_rate: {sigma_sq: 0.25}
scale_by_dt: true
