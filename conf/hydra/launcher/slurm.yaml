# Cluster sweeps on SLURM: `python -m beacon.train -m hydra/launcher=slurm ...` (extends the plugin's submitit_slurm).
# Needs the plugin: pip install hydra-submitit-launcher. Adjust partition, time and resources to your cluster.
defaults:
  - submitit_slurm

timeout_min: 240
cpus_per_task: 8
gpus_per_node: 1
tasks_per_node: 1
mem_gb: 64
nodes: 1
partition: null
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
