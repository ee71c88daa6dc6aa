# Log every run to an MLflow tracking store (docs/tracking.md); needs the tracking extra (make install has it).
defaults:
  - tracking_schema

name: mlflow
uri: ${oc.env:MLFLOW_TRACKING_URI,${spap.default_tracking_uri:}}   # [-] ours: sqlite:///outputs/mlflow.db, a local SQLite store beside the runs (spap.config.defaults); MLFLOW_TRACKING_URI, if set, wins
experiment: null           # [-] ours: null logs each pipeline into an experiment of its name (sweep, table1, ...)
recordings_copied_max: 20  # [files] ours: up to the sweeps' record_cap the .rrd files are copied; more are listed by path
file_copied_max_mb: 100.0  # [MB] ours: a larger result file (a huge episodes.parquet) is logged as its path, not copied
finish_timeout_s: 300.0    # [s] ours: a finished run waits this long for its logging, then warns (the results are written)
