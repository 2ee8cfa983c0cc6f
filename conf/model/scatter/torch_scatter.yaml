# The torch-scatter extension (`make setup` builds it); select with model/scatter=torch_scatter.
_target_: beacon.geometry.scatter.TorchScatterExtension
