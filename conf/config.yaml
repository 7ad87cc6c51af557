# lunarexp: one run = registry check -> train -> evaluate -> store.
# Groups compose onto the typed schema (lunarexp/config/schema.py); `scale` comes last so
# a preset can adjust other groups (each departure from the report is named there).
defaults:
  - lunarexp_schema
  - robot: magnecko_like
  - contact: rigid
  - physics: report
  - terrain: perlin_gentle
  - reward: report
  - curriculum: report
  - ppo: report
  - eval: report
  - db: sqlite
  - scale: smoke
  - _self_

seed: 0
force: false

hydra:
  job:
    chdir: false
  run:
    dir: ${results_dir}/hydra/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${results_dir}/hydra/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  help:
    app_name: lunarexp
    header: |
      lunarexp: train (rsl-rl PPO) and evaluate a lunar quadruped under rigid or granular
      (RFT) contact; every run and rollout is recorded in the database at db.url.
      A completed config is served from the database unless force=true.
    footer: |
      Examples:
        lunarexp contact=soft seed=1
        lunarexp -m contact=rigid,soft seed=0,1,2 hydra/launcher=joblib
        lunarexp --config-dir sweeps --config-name zeta_sensitivity -m
      Keys are documented in lunarexp/config/schema.py; `--cfg job` prints the composition.
