# Hydra's settings for every command but beacon.train (conf/<command>.yaml selects them). Hydra itself writes
# nothing: no .hydra/ folder, no log file, and a run's folder is the current directory. A command that writes a
# folder writes it where its docstring says, or into hydra.run.dir when that is given, or, in a -m sweep, into the
# sweep's job folder multirun/<date>/<time>/<job number> (beacon.cli.output_dir).
defaults:
  - override job_logging: none
run:
  dir: .
sweep:
  dir: ${oc.select:paths.multirun_dir,multirun}/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra.job.num}
output_subdir: null
job:
  chdir: false
help:
  app_name: python -m beacon.${hydra.job.name}
# Logging as without Hydra (warnings and errors, as bare messages on stderr), Hydra's own lines as Hydra prints them.
hydra_logging:
  formatters:
    plain:
      format: "%(message)s"
  handlers:
    plain:
      class: logging.StreamHandler
      formatter: plain
      stream: ext://sys.stderr
  root:
    level: WARNING
    handlers: [plain]
  loggers:
    hydra:
      level: INFO
      handlers: [console]
      propagate: false
