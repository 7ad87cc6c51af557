# @package _global_
# One machine, 2 cores, 10-15 minutes per rigid run: enough to learn a visible improvement
# (tracking error on the slow traversal clearly below the untrained policy's).
# Departures from the report, each because it is what learns in this budget (measured
# reasons and numbers: docs/quick-preset.md); the reward's live in conf/reward/quick.yaml,
# the centre of the lunarexp-tune study whose best weights, exported as
# conf/reward/tuned_quick.yaml, are what quick composes (docs/tuning.md):
#  - networks [256, 128, 64] instead of [512, 256, 128]: the PPO update dominates on CPU
#    (0.71 vs 1.05 s per iteration at 256 envs), so 50 % more iterations in the budget;
#  - tracking width narrower than the report's 0.25 (0.1 at first, now 0.02: below), and
#    a progress term (lin_vel_progress, weight 0.5: speed along the command / command speed, clipped to [-1, 1]). docs/conventions.md
#    "Tracking width": with 0.25 standing still under a 0.2 m/s command earns 85 % of the reward. Measured
#    here, 600 iterations each: sigma^2 0.1 alone walked the fast traversal (tracking error
#    0.53) but stood still on the slow one (1.00); sigma^2 0.04 alone learned less (0.84 /
#    0.99). The policy's first gait is a fast one, and any Gaussian width pays standing
#    better than overshooting a slow command; the progress term pays nothing for standing;
#  - initial action std 0.5 instead of 1.0 (with 1.0 exploration kicks the 13.5 kg robot
#    into the air in lunar gravity);
#  - small base z-velocity and roll/pitch-rate penalties (not in the report) against hopping;
#  - commands |vx|, |vy| <= 0.5 m/s and |yaw rate| <= 0.5 rad/s instead of 1.0 / 0.75: above
#    ~0.5 m/s this leg length runs in lunar gravity (Froude ~0.5), and the evaluation asks
#    for 0.2 and 0.4 m/s;
#  - physics=fast (conf/physics/fast.yaml): collisions of the feet only, the same
#    simulation while an episode runs (tests/envs/test_physics_equivalence.py), a few
#    per cent cheaper;
#  - a gait clock (gait_phase, weight 1.0; lunarexp/envs/gait_clock.py): the policy sees
#    sin/cos of a 2 Hz clock and is paid for foot clearances that follow a trot with 3 cm
#    swings. Measured (docs/ablations.md, rigid seed 0, 600 iterations): without it the
#    gait came from the exploration noise and the mean action stood still in 3-5 of 10 slow
#    traversals (net tracking error 0.62 slow / 0.34 fast, duty 0.56 / 0.32, swing 0.7 / 2.1
#    cm); with it every traversal trots: 0.29 / 0.23, duty 0.48 / 0.46, swing 3.4 cm;
#  - the progress term with overshoot_slope 3 (a tent peaking at the command, falling three
#    times as fast above it): with the clock the policy overshot both commands by 26-32 %
#    under the term's flat top; slope 1 gave 0.23 / 0.12 net tracking error (seed 0), slope
#    3 0.24 / 0.05 (seed 0; seed 1 0.50 / 0.19 against 0.19 / 0.19: the slow overshoot is
#    not a matter of the term's shape, docs/ablations.md "This wave's levers");
#  - swing_foot_depth (weight -10, not in the report): a linear charge for the depth of the
#    feet the clock has in swing below the soil surface. Without it every soft policy
#    shuffled on every seed (swing clearance -0.4 to -2.5 cm, duty 0.6-0.85); with it,
#    seeds 0 and 1 step 3.5-3.9 cm clear of the soil at duty 0.48-0.53 and track within
#    7 %. On rigid ground it only sees the contact's penetration (~1 mm);
#  - tracking width sigma^2 0.02 (not 0.1) with the base linear velocity in the policy's
#    input (env.policy_sees_base_linvel): with 0.1 every seed overshot the slow command by
#    a constant +0.05 m/s (net tracking error 0.24-0.50); the narrow kernel alone gave
#    0.15-0.18, the velocity alone 0.15-0.24, both together 0.04-0.07 slow, 0.006-0.015
#    fast on rigid seeds 0-2;
#  - the command ramped in over the first second of each episode (env.command_ramp_s 1.0,
#    alike for both contact models and in evaluation): with the narrow kernel the soil
#    policy of seed 0 pushed off so hard under the 0.4 m/s step command that a stance foot
#    sank 9 cm and its shank touched the soil 0.56 s into 9 of 10 fast traversals; the same
#    policy, driven with the command ramped over 1 s, fell in none;
#  - the soil phase starts from the finished rigid policy (scale.transfer_iteration 600)
#    and runs 600 iterations with every curriculum restarted (curriculum.soft_count
#    from_zero), 1.7x the default's 360: with the depth charge it is what steps;
#  - in the soil phase only, half the planar commands drawn as a speed uniform in
#    [0, 0.5] m/s and half from the box (env.cmd_speed_max_m_s 0.5, cmd_speed_share 0.5,
#    cmd_speed_soil_only: the rigid twin draws from the box and is the plain rigid run):
#    35 % of the soil phase's commands slower than 0.25 m/s instead of 20 %. With the box
#    alone (code 08408ce, seeds 0-2) the soil policies tracked the slow command within
#    0.143 / 0.042 / 0.136 with seed 2's feet 0.9 cm clear of the soil in the fast
#    traversal; with the mixture 0.105 / 0.073 / 0.032, every seed 1.6-3.4 cm clear and 0
#    falls. The same mixture in both phases made rigid seed 1 overshoot (docs/ablations.md).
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
