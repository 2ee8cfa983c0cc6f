# Native PyTorch scatter (index_add_ / scatter_reduce_); no extension needed. The one backend of every BEV
# branch of the model (the builder passes it to each as scatter_backend).
_target_: beacon.geometry.scatter.TorchScatter
