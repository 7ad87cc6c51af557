# Report's curricula, in iterations of its 2000-iteration run (scaled to scale.iterations).
name: report
reference_iterations: 2000
smoothing_off_iterations: 200
smoothing_ramp_iterations: 50
terrain_start_rigid: 1000
terrain_start_soft: 1100
terrain_update_every: 50
terrain_difficulty_per_iteration: 0.75e-3
transfer_iteration: 800
# Soft run after the transfer: continue_twin = iterations 800..2000 (same PPO budget as
# rigid); from_zero = the report's "start training from 0 episodes" (2000 more, curricula
# restarted). See SoftIterationCount in lunarexp/config/schema.py.
soft_count: continue_twin
