# SLURM scale-out: one job per run, results in a shared PostgreSQL database and artifacts
# under a results_dir that every node sees at the same path (a shared file system).
#   lunarexp --config-dir sweeps --config-name slurm -m scale=paper seed=0,1,2 contact=rigid,soft \
#       db.url=postgresql+psycopg://user:pw@host/db results_dir=/shared/lunarexp
# The launcher is submitit's SLURM launcher with one change (hydra_plugins/lunarexp_launcher):
# a soft job is submitted with --dependency=afterany on the job training its rigid twin, so
# it stays pending, holding no node, until that twin is trained.
# Edit for your cluster: partition (and account/qos if it needs them), cpus_per_task (one
# node's cores: collection threads scale with them), mem_gb, timeout_min (a paper-scale soft
# run is ~7 h on 2 cores; see docs/scale-out.md).
defaults:
  - config
  - override hydra/launcher: lunarexp_slurm
  - _self_

hydra:
  launcher:
    timeout_min: 2880
    cpus_per_task: 32
    mem_gb: 64
    nodes: 1
    tasks_per_node: 1
    partition: null
    array_parallelism: 64
