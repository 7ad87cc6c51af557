# quick's reward (conf/scale/quick.yaml composes it; each departure from the report and its
# measured reason is listed there): the report's table plus a progress term, a gait clock,
# a charge for swing feet left in the soil and small anti-hopping penalties, with a
# narrower tracking kernel. It is also the centre of the `lunarexp-tune --space quick`
# study (tune/quick.yaml).
name: quick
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
  lin_vel_progress: 0.5
  swing_foot_depth: -10.0
  lin_vel_z: -1.0
  ang_vel_xy: -0.05
  gait_phase: 1.0
smoothing: [joint_torque, joint_acceleration, action_rate, total_power]
params:
  track_lin_vel: {sigma_sq: 0.02}
  track_yaw_rate: {sigma_sq: 0.25}
  lin_vel_progress: {overshoot_slope: 3.0}
scale_by_dt: true
