# The controlled rigid-vs-soil study (project issue 31; docs/study.md).
#   lunarexp-study run --db sqlite:///results/study.db            # train, evaluate, effects
#   lunarexp-study status --db sqlite:///results/study.db         # what is done
#   lunarexp-study effects --db sqlite:///results/study.db --html # tables of what is done
# Keys: lunarexp/study/definition.py (StudyConfig). Override any on the command line,
# e.g. `seeds=[10,11] only_arms=[R,R_plus,S]`.
defaults:
  - study_schema
  - _self_

name: rigid_vs_soil
scale: quick
# Fresh seeds: seeds 0-4 took part in choosing quick's recipe (docs/ablations.md,
# docs/tuning.md), so none of them is used here.
seeds: [10, 11, 12, 13, 14]
variant_seeds: [10, 11, 12]
# 20 + 20 paired traversals (slow, fast) per evaluation, home evaluations included.
traversals: 20
run_overrides: []

arms:
  R:
    overrides: [contact=rigid]
    about: rigid policy; the twin every soil arm and R_plus start from
  R_plus:
    # The soil phase (iterations, restarted curricula, speed draw) on rigid ground, from R.
    overrides: [contact=rigid, curriculum.soil_phase_on_rigid=true]
    about: budget-matched rigid control, the soil phase trained on rigid ground from R
  S:
    overrides: [contact=soft]
    about: Li RFT soil at zeta 2.08e5 N/m^3, from R
  S_report:
    overrides: [contact=soft_report]
    about: Li RFT soil at the report's zeta 2.15e7 N/m^3, from R
  rft3d:
    overrides: [contact=rft3d]
    about: 3D-RFT soil, from R
  R_nolinvel:
    overrides: [contact=rigid, env.policy_sees_base_linvel=false]
    variant: true
    about: the report's observation set (no base linear velocity), rigid
  S_nolinvel:
    overrides: [contact=soft, env.policy_sees_base_linvel=false]
    variant: true
    about: the report's observation set, soil, from R_nolinvel
  S_noshaping:
    # Its twin is the rigid run with the same reward (the pipeline's twin rule), not R;
    # ++ sets the weight whether or not the scale's reward preset lists the term.
    overrides: [contact=soft, ++reward.weights.swing_foot_depth=0.0]
    variant: true
    about: soil without the swing-foot depth charge (its twin trains without it too)

only_arms: null
grounds: [rigid, soft, soft_report]
evaluated_arms: [R, R_plus, S, S_report, rft3d]

effects:
  rigid_arm: R
  budget_arm: R_plus
  soil_arms: {S: soft, S_report: soft_report, rft3d: rft3d}
  variant_pairs: {S_nolinvel: R_nolinvel, S_noshaping: R}
  rigid_ground: rigid
  zeta_grounds: [soft, soft_report]
