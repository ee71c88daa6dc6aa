"""Experiment tracking in MLflow: every run, experiment row and multirun job as an MLflow run (docs/tracking.md).

content (what a run directory says) -> store (one MLflow run per directory) -> agent / session (a live
run, logged beside it) and multirun (a Hydra multirun's parent and summary); query reads them back.
"""
