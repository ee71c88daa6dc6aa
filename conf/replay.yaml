# python -m pipelines.replay run=DIR episode=K [planner=spap | planners=[spap,mpc_agg]]: re-simulate one episode with a rerun recording.
defaults:
  - replay_schema
  - planner: null   # planner=NAME (e.g. spap) checks the run ran that planner; null: the run's planner
  - tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override hydra/job_logging: spap

run: ???        # a finished run directory (has .hydra/config.yaml and episodes.parquet)
episode: ???    # episode id K
planners: []    # a paired replay: e.g. [spap,mpc_agg], each planner's run in run/rows/NAME, on one timeline

hydra:
  job:
    name: replay   # its log file (replay.log) and run folder (outputs/replay/<time>)
