# SLURM scale-out through hydra-submitit-launcher: one job per run, results in a shared
# PostgreSQL database (pass db.url=postgresql+psycopg://user:pw@host/db).
#   lunarexp --config-dir sweeps --config-name slurm -m scale=paper seed=0,1,2 contact=rigid,soft \
#       db.url=postgresql+psycopg://...
# Locally, the same sweep runs with submitit's local executor: hydra/launcher=submitit_local.
defaults:
  - config
  - override hydra/launcher: submitit_slurm
  - _self_

hydra:
  launcher:
    timeout_min: 2880
    cpus_per_task: 32
    mem_gb: 64
    nodes: 1
    tasks_per_node: 1
    partition: null
    # Soft jobs wait for their rigid twins: keep the array large enough to run both.
    array_parallelism: 64
