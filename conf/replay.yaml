# python -m pipelines.replay run=DIR episode=K [planner=spap | planners=[spap,mpc_agg]]: re-simulate one episode with a rerun recording.
defaults:
  - replay_schema
  - planner: null   # planner=NAME (e.g. spap) checks the run ran that planner; null: the run's planner
  - tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - override hydra/job_logging: spap

run: ???        # a finished run directory (has .hydra/config.yaml and episodes.parquet)
episode: ???    # episode id K
planners: []    # a paired replay: e.g. [spap,mpc_agg], each planner's run in run/rows/NAME, on one timeline

hydra:
  callbacks:
    multirun:   # a multirun's summary table and MLflow parent run (spap.tracking.multirun)
      _target_: spap.tracking.multirun.MultirunTracking
  run:
    dir: outputs/replay/${now:%Y-%m-%d_%H-%M-%S}
  job:
    name: replay      # the log file's name, replay.log
    chdir: false
