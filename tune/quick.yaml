# Search space of `lunarexp-tune --space quick`: the weights of quick's own terms (the
# gait clock, the swing-depth charge, the progress term, the anti-hopping penalty) and the
# two report terms that most shape a soil gait (undesired contacts end soil episodes; the
# action-rate charge sets how hard a foot may be pulled out), around quick's reward
# (conf/reward/quick.yaml, the `base`). Run it with scale=quick among the overrides and
# --enqueue-base, so the study measures its starting point beside its samples.
# Half a decade either side of the base value: a study on 2 cores runs tens of trials,
# not hundreds, so the box is kept to where the measured recipe already walks.
base: quick
terms:
  gait_phase:        {sign: 1,  low: 0.3,   high: 3.0}
  swing_foot_depth:  {sign: -1, low: 3.0,   high: 30.0}
  lin_vel_progress:  {sign: 1,  low: 0.15,  high: 1.5}
  lin_vel_z:         {sign: -1, low: 0.3,   high: 3.0}
  undesired_contact: {sign: -1, low: 0.3,   high: 3.0}
  action_rate:       {sign: -1, low: 0.025, high: 0.25}
