# CSV metrics under the run folder (no account, no network).
_target_: lightning.pytorch.loggers.CSVLogger
save_dir: ${hydra:runtime.output_dir}
name: logs
version: ""
