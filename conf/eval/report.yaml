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
# Stance (foot_samples.contact, gait table): one rule for both contact models on the
# vertical foot force; touch down above 20 %, lift off below 10 % of the static foot load
# 5.47 N; shorter swings are contact flicker, shorter stances grazes (lunarexp.analysis.gait).
stance:
  touchdown_n: 1.1
  liftoff_n: 0.55
  min_stance_s: 0.06
  min_swing_s: 0.06
# distance_m = length of the base path after a 1 s moving average: sway at the gait
# frequency is not distance (1 cm at 1.5 Hz adds 5.5 % at 0.2 m/s to the raw path, which
# rollouts.path_length_m keeps). See lunarexp.analysis.metrics.DISTANCE_WINDOW_S.
distance_window_s: 1.0
