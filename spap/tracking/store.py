"""An MLflow tracking store holding spap's runs: one MLflow run per run directory.

A run directory remembers its MLflow run in ``tracking.json`` (per store URI), so logging the same
directory again (a resume, ``pipelines.track``, a reused experiment row) continues that run instead of
creating a second one. MLflow is imported here only: the rest of spap runs without it.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from spap.sweep.outputs import atomic_write_text
from spap.tracking.content import (
    EXPERIMENT_KIND,
    EXPERIMENT_KIND_TAG,
    NOTE_TAG,
    TRACKING_FILE,
    RunContent,
    experiment_description,
)

PARENT_TAG = "mlflow.parentRunId"
PARAMS_PER_BATCH, METRICS_PER_BATCH = 100, 1000  # MLflow's limits per log_batch call
LISTED_FILE = "artifact_paths.txt"  # the files logged by path, one per line


def sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:////abs/path`` URI, else None."""
    return Path(uri[len("sqlite:///") :]) if uri.startswith("sqlite:////") else None


def known_run(run_dir: Path, uri: str) -> str | None:
    """The MLflow run id that ``run_dir`` was logged as in the store at ``uri``, or None."""
    path = Path(run_dir) / TRACKING_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text()).get("runs", {}).get(uri, {}).get("run_id")
    except (ValueError, AttributeError):
        return None


def remember_run(run_dir: Path, uri: str, run_id: str, experiment_id: str) -> None:
    """Write (or update) ``run_dir/tracking.json``: this directory is run ``run_id`` in the store at ``uri``."""
    path = Path(run_dir) / TRACKING_FILE
    try:
        saved = json.loads(path.read_text()) if path.is_file() else {}
    except ValueError:
        saved = {}
    saved.setdefault("runs", {})[uri] = {"run_id": run_id, "experiment_id": experiment_id}
    atomic_write_text(path, json.dumps(saved, indent=2) + "\n")


def _epoch_ms(utc: str | None) -> int | None:
    """An ISO 8601 time (a manifest's started_utc / finished_utc) in ms since the epoch; None if unknown, so
    a run logged afterwards shows when it ran, not when it was logged."""
    try:
        return int(_dt.datetime.fromisoformat(str(utc)).timestamp() * 1000) if utc else None
    except ValueError:
        return None


def _batches(items: list[Any], size: int) -> Iterator[list[Any]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


class Store:
    """The MLflow tracking store at ``uri`` (absolute: see ``absolute_uri``)."""

    def __init__(self, uri: str) -> None:
        from mlflow.tracking import MlflowClient

        # their set-up chatter ("Creating initial MLflow database tables...")
        for name in ("mlflow", "alembic"):
            logging.getLogger(name).setLevel(logging.WARNING)
        self.uri = uri
        database = sqlite_path(uri)
        if database is not None:
            database.parent.mkdir(parents=True, exist_ok=True)
        self.client = MlflowClient(tracking_uri=uri)

    def experiment_id(self, name: str, pipeline: str | None = None) -> str:
        """The id of experiment ``name``, created when missing (a SQLite store keeps its artifacts beside it),
        tagged as model development with a description (``pipeline``'s, default ``name``)."""
        found = self.client.get_experiment_by_name(name)
        if found is not None:
            if found.lifecycle_stage == "deleted":
                self.client.restore_experiment(found.experiment_id)
            experiment_id = str(found.experiment_id)
            tagged = found.tags.get(EXPERIMENT_KIND_TAG) == EXPERIMENT_KIND
        else:
            database = sqlite_path(self.uri)
            location = (
                (database.parent / "mlartifacts" / name).as_uri() if database is not None else None
            )
            experiment_id = self.client.create_experiment(name, artifact_location=location)
            tagged = False
        if not tagged:  # a store made before these tags gets them too
            self.client.set_experiment_tag(experiment_id, EXPERIMENT_KIND_TAG, EXPERIMENT_KIND)
            self.client.set_experiment_tag(
                experiment_id, NOTE_TAG, experiment_description(pipeline or name)
            )
        return experiment_id

    def _existing(self, run_id: str | None) -> Any:
        if run_id is None:
            return None
        from mlflow.exceptions import MlflowException

        try:
            run = self.client.get_run(run_id)
        except MlflowException:
            return None
        return run if run.info.lifecycle_stage == "active" else None

    def begin(
        self,
        content: RunContent,
        experiment: str,
        parent_id: str | None = None,
        continue_run: bool = True,
    ) -> str:
        """Start (or, when ``run_dir`` was logged here before and ``continue_run``, continue) the run of
        ``content``'s directory with its params and tags; returns its run id."""
        from mlflow.entities import Param, RunStatus, RunTag

        existing = self._existing(known_run(content.run_dir, self.uri)) if continue_run else None
        tags = {**content.tags, **({PARENT_TAG: parent_id} if parent_id else {})}
        if existing is not None:
            run_id, experiment_id = existing.info.run_id, existing.info.experiment_id
            self.client.update_run(run_id, status=RunStatus.to_string(RunStatus.RUNNING))
            logged = existing.data.params
            params = {
                k: v for k, v in content.params.items() if k not in logged
            }  # params never change in MLflow
        else:
            experiment_id = self.experiment_id(experiment, content.pipeline)
            run_id = self.client.create_run(
                experiment_id,
                run_name=content.name,
                tags={},
                start_time=_epoch_ms(content.tags.get("started_utc")),
            ).info.run_id
            params = content.params
        for batch in _batches([Param(k, v) for k, v in params.items()], PARAMS_PER_BATCH):
            self.client.log_batch(run_id, params=batch)
        for batch in _batches([RunTag(k, v) for k, v in tags.items()], PARAMS_PER_BATCH):
            self.client.log_batch(run_id, tags=batch)
        remember_run(content.run_dir, self.uri, run_id, experiment_id)
        return run_id

    def complete(self, run_id: str, content: RunContent, experiment: str) -> None:
        """Log ``content``'s metrics, tags and files to ``run_id``, then its children, and mark it finished."""
        from mlflow.entities import Metric, RunTag

        now_ms = int(time.time() * 1000)
        metrics = [Metric(k, v, now_ms, 0) for k, v in content.metrics.items()]
        for batch in _batches(metrics, METRICS_PER_BATCH):
            self.client.log_batch(run_id, metrics=batch)
        for batch in _batches([RunTag(k, v) for k, v in content.tags.items()], PARAMS_PER_BATCH):
            self.client.log_batch(run_id, tags=batch)
        for path in content.files:
            folder = path.parent.relative_to(content.run_dir).as_posix()
            self.client.log_artifact(
                run_id, str(path), artifact_path=None if folder == "." else folder
            )
        if content.listed:
            self.client.log_text(
                run_id, "".join(f"{p.resolve()}\n" for p in content.listed), LISTED_FILE
            )
        for child in content.children:
            # a multirun's jobs log themselves; a reused row was logged before
            if not self.finished(child.run_dir):
                self.log(child, experiment, parent_id=run_id)
        self.client.set_terminated(
            run_id, "FINISHED", end_time=_epoch_ms(content.tags.get("finished_utc"))
        )

    def log(self, content: RunContent, experiment: str, parent_id: str | None = None) -> str:
        """Log a finished run directory (and its children) in one go; returns its run id."""
        run_id = self.begin(content, experiment, parent_id)
        self.complete(run_id, content, experiment)
        return run_id

    def finished(self, run_dir: Path) -> bool:
        """Whether ``run_dir`` is already a finished run in this store."""
        run = self._existing(known_run(run_dir, self.uri))
        return run is not None and run.info.status == "FINISHED"

    def end(self, run_id: str, status: str) -> None:
        """Mark ``run_id`` ended with ``status`` (KILLED, FAILED)."""
        self.client.set_terminated(run_id, status)

    def delete(self, run_id: str) -> None:
        """Remove a run that never did any work (its command was refused)."""
        self.client.delete_run(run_id)
