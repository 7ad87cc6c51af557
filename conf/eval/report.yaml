# Report's traversals: 10 m at 0.2 m/s (50 s) and at 0.4 m/s (25 s), side command up to
# 50 % of forward, yaw rate U[-0.05, 0.05] rad/s, gently sloped terrain.
name: report
scenarios:
  - {name: slow, speed_m_s: 0.2, duration_s: 50.0}
  - {name: fast, speed_m_s: 0.4, duration_s: 25.0}
side_fraction_max: 0.5
yaw_rate_max_rad_s: 0.05
terrain_difficulty: 0.3
# Joint torque and power per control step: means over its physics substeps (physics) or
# one reading at its end (step_end, the report's; misses ~40 % of a 1.5 Hz gait's power).
power_sampling: physics
