# Arguments of lightning.Trainer. CPU by default; `trainer.accelerator=gpu` (or auto) on a GPU machine.
_target_: lightning.Trainer
accelerator: cpu
devices: 1
precision: 32-true
max_epochs: 1
accumulate_grad_batches: 1
gradient_clip_val: null
deterministic: false
# torch.autograd anomaly detection: slow, names the operation that produced a NaN/inf.
detect_anomaly: false
log_every_n_steps: 10
enable_progress_bar: true
