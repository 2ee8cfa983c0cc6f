# Where things live. Relative paths resolve against the directory the command is started from.
root_dir: ${oc.env:BEACON_ROOT,.}
data_dir: ${oc.env:BEACON_DATA,${paths.root_dir}/data}
runs_dir: ${paths.root_dir}/runs
multirun_dir: ${paths.root_dir}/multirun
# Local folders of pretrained weights (never a hub download); see docs/configs.md.
weights_dir: ${oc.env:BEACON_WEIGHTS,${paths.root_dir}/weights}
