# Native PyTorch scatter (index_add_ / scatter_reduce_); no extension needed.
_target_: beacon.geometry.scatter.TorchScatter
