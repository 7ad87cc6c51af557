# lunarexp: one run = registry check -> train -> evaluate -> store.
# Groups compose onto the typed schema (lunarexp/config/schema.py); `scale` comes last so
# a preset can adjust other groups (each departure from the report is named there).
defaults:
  - lunarexp_schema
  - robot: magnecko_like
  - contact: rigid
  - terrain: flat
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
