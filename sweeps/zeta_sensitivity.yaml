# Sensitivity of the soft gait to the regolith stress density zeta (N/m^3):
# the unit-consistent derivation (2.08e5, contact=soft), the 3D-RFT estimate of Agarwal
# et al. for a lunar simulant (~6e5), a stiff medium (2e6) and the report's published
# value (2.15e7, docs/conventions.md "Zeta units"). All share one rigid twin per seed.
#   lunarexp --config-dir sweeps --config-name zeta_sensitivity -m
defaults:
  - config
  - override hydra/launcher: joblib
  - _self_

contact:
  zeta: 2.08e5

hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      contact: soft
      contact.zeta: 2.08e5,6.0e5,2.0e6,2.15e7
      seed: 0
