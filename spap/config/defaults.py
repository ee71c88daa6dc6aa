"""Defaults that code reads before any config is composed (standard library only)."""

# ours: a local SQLite store beside the runs (MLflow's default backend); MLFLOW_TRACKING_URI, if set,
# wins. conf/tracking/mlflow.yaml reads it through the ${spap.default_tracking_uri:} resolver.
DEFAULT_TRACKING_URI = "sqlite:///outputs/mlflow.db"
