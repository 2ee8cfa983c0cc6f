# TensorBoard event files under the run folder: tensorboard --logdir runs/
_target_: lightning.pytorch.loggers.TensorBoardLogger
save_dir: ${paths.runs_dir}
name: tensorboard
version: ""
