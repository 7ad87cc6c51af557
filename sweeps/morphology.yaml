# Leg and foot co-design: thigh and shank length and foot radius, under both contacts.
# (Total mass follows the links: 0.2 kg/m aluminium.)
#   lunarexp --config-dir sweeps --config-name morphology -m
defaults:
  - config
  - override hydra/launcher: joblib
  - _self_

hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      contact: rigid,soft
      robot.thigh_m: 0.18,0.22,0.26
      robot.shank_m: 0.20,0.24,0.28
      robot.foot_radius_m: 0.02,0.03,0.04
