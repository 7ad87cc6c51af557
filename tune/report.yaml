# Search space of `lunarexp-tune --space report`: reward weights around the report's table
# (conf/reward/report.yaml, the `base` preset). Each entry is a log-uniform range on the
# weight's magnitude; `sign` is the term's (+1 tracking, -1 penalty) and must agree with
# the base preset. The Optuna parameter is named `reward.<term>` and holds the magnitude.
#
# track_lin_vel is left out on purpose: it stays at the base value (1.0) as the reward's
# scale anchor. Scaling every weight together changes PPO's effective step size and
# entropy bonus, not which gait is best, so sampling all ten terms would spend a
# dimension on a near-redundant direction. Add it here to search it anyway.
#
# Ranges: a decade either side of the report value for the shaping terms, two decades for
# the torque/acceleration/power penalties, whose scale the report set by hand from rigid
# contact and which granular contact changes most (sinkage raises torque and power).
base: report
terms:
  track_yaw_rate:        {sign: 1,  low: 0.05,   high: 5.0}
  flat_orientation:      {sign: -1, low: 0.02,   high: 2.0}
  joint_limit_violation: {sign: -1, low: 0.1,    high: 10.0}
  undesired_contact:     {sign: -1, low: 0.1,    high: 10.0}
  foot_impact_velocity:  {sign: -1, low: 0.06,   high: 6.0}
  joint_torque:          {sign: -1, low: 1.0e-7, high: 1.0e-3}
  joint_acceleration:    {sign: -1, low: 1.0e-9, high: 1.0e-5}
  action_rate:           {sign: -1, low: 0.008,  high: 0.8}
  total_power:           {sign: -1, low: 1.0e-8, high: 1.0e-4}
