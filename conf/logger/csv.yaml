# CSV metrics under the run folder (no account, no network).
_target_: lightning.pytorch.loggers.CSVLogger
save_dir: ${paths.runs_dir}
name: logs
version: ""
