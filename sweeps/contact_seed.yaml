# The report's comparison with uncertainty: rigid and soft, three seeds, 2 parallel jobs.
#   lunarexp --config-dir sweeps --config-name contact_seed -m [scale=quick]
# Soft runs reuse (or wait for) their rigid twins, so no rigid run is trained twice.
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
      seed: 0,1,2
