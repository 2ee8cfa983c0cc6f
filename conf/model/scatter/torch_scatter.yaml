# The torch-scatter extension (`make setup` builds it) for every BEV branch of the model: model/scatter=torch_scatter.
_target_: beacon.geometry.scatter.TorchScatterExtension
