# Run and sweep folders are named from the choices (experiment, ablation, seed), e.g. full-no_gate-s0.
run:
  dir: ${paths.runs_dir}/${now:%Y-%m-%d}/${now:%H-%M-%S}-${run_name}
sweep:
  dir: ${paths.multirun_dir}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${run_name}
job:
  chdir: false
