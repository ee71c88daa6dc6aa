# @package hydra
# Where every pipeline's runs go, and what a multirun adds: one file, named in each pipeline's defaults
# (hydra/run_layout: spap); each pipeline sets only hydra.job.name (its log file's and run folder's name).
callbacks:
  multirun:   # a multirun's summary table and MLflow parent run (spap.tracking.multirun)
    _target_: spap.tracking.multirun.MultirunTracking
run:
  dir: outputs/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
