# Lightning DDP: one process per device, gradients all-reduced (gloo on CPU, NCCL on GPUs). `trainer.devices=N`
# sets the process count; on a GPU machine add `trainer.accelerator=gpu`. Every rank trains and evaluates its share
# of val (gathered, so metrics equal a single process'); rank 0 writes the files. Local sweeps (-m) with DDP are
# refused: sweep with hydra/launcher=slurm, which starts the processes itself. See docs/configs.md.
defaults:
  - default

strategy: ddp
devices: 2
