# Weights & Biases, offline by default (no account, no network): `wandb sync` the run folder later, or set
# logger.offline=false with WANDB_API_KEY to log live.
_target_: lightning.pytorch.loggers.WandbLogger
save_dir: ${paths.runs_dir}
project: beacon
name: ${run_name}
offline: true
