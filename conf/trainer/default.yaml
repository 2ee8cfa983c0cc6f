# Arguments of lightning.Trainer. CPU by default; `trainer.accelerator=gpu` (or auto) on a GPU machine.
_target_: lightning.Trainer
accelerator: cpu
devices: 1
precision: 32-true
# Each stage ends after its optim.<stage>.max_steps optimiser steps, however many epochs that takes (-1: no epoch
# limit). A positive max_epochs that ends a stage earlier is reported as a warning.
max_epochs: -1
accumulate_grad_batches: 1
gradient_clip_val: null
deterministic: false
# torch.autograd anomaly detection: slow, names the operation that produced a NaN/inf.
detect_anomaly: false
log_every_n_steps: 10
enable_progress_bar: true
