"""Reading the tracking store back: log a finished run directory, list runs, compare N runs.

The run directories are the truth and the store their index (``pipelines.runs`` lists what the store
holds; ``pipelines.track`` adds a directory made untracked or while the store was down).
"""

from __future__ import annotations

import datetime as _dt
import re
from pathlib import Path
from typing import Any

import pandas as pd

from spap.config.diff import spread
from spap.errors import UserError
from spap.sweep.stats import paired_columns
from spap.tracking.content import (
    MAIN_TABLES,
    ArtifactLimits,
    main_table,
    read_manifest,
    run_content,
)
from spap.tracking.store import PARENT_TAG, Store, sqlite_path
from spap.tracking.warm import absolute_uri

SHOWN_METRICS = ["safety_rate", "average_speed", "final_speed"]


class TrackingError(RuntimeError):
    """The tracking store could not be read or written."""


def open_store(uri: str, must_exist: bool = False) -> Store:
    """The store at ``uri``; a UserError naming ``tracking.uri`` when a SQLite store to read is not there."""
    uri = absolute_uri(uri)
    database = sqlite_path(uri)
    if must_exist and database is not None and not database.is_file():
        raise UserError(
            f"tracking.uri={uri!r} is not allowed: no tracking store there yet (a tracked run creates "
            "it; python -m pipelines.track run=DIR logs a finished run into it)"
        )
    try:
        return Store(uri)
    except Exception as exc:
        raise TrackingError(
            f"cannot open the tracking store at {uri}: {' '.join(str(exc).split())[:300]}"
        ) from None


DEFAULT_LIMITS = ArtifactLimits()  # what a run dir logs when the caller sets no limits


def log_run_dir(
    run_dir: Path,
    uri: str,
    experiment: str | None = None,
    limits: ArtifactLimits = DEFAULT_LIMITS,
) -> str:
    """Log a finished run directory (an experiment with its rows, a multirun with its jobs) into the store;
    a directory logged there before continues its run. Returns the run id."""
    run_dir = Path(run_dir)
    if read_manifest(run_dir) is None:
        raise UserError(
            f"run={str(run_dir)!r} is not allowed: expected a finished run directory with manifest.json "
            "(a sweep, an experiment, a bench, a replay or a multirun folder)"
        )
    content = run_content(run_dir, limits)
    if experiment is None:
        experiment = (
            content.children[0].pipeline
            if content.pipeline == "multirun" and content.children
            else content.pipeline
        )
    store = open_store(uri)
    try:
        return store.log(content, experiment)
    except Exception as exc:
        raise TrackingError(
            f"cannot log {run_dir} to {store.uri}: {' '.join(str(exc).split())[:300]}"
        ) from None


def _headline(metrics: dict[str, float]) -> str:
    """A few numbers that identify a run: per planner safety and average speed, claims held."""
    parts = []
    if "safety_rate" in metrics and "average_speed" in metrics:
        parts.append(f"{100 * metrics['safety_rate']:.1f}% {metrics['average_speed']:.2f} m/s")
    for key in sorted(
        k
        for k in metrics
        if k.count("/") == 1 and k.endswith("/safety_rate") and not k.startswith("vs_")
    ):
        planner = key.split("/")[0]
        speed = metrics.get(f"{planner}/average_speed")
        parts.append(
            f"{planner} {100 * metrics[key]:.1f}%"
            + (f" {speed:.2f} m/s" if speed is not None else "")
        )
    if "claims_checked" in metrics:
        parts.append(f"claims {metrics.get('claims_held', 0):.0f}/{metrics['claims_checked']:.0f}")
    return "; ".join(parts)


def list_runs(
    uri: str,
    pipeline: str | None = None,
    filter_string: str = "",
    children: bool = False,
    top: int = 50,
) -> pd.DataFrame:
    """The store's runs, newest first: id, name, pipeline, status, start, commit, overrides, headline, run dir."""
    from mlflow.exceptions import MlflowException

    store = open_store(uri, must_exist=True)
    experiments = [e.experiment_id for e in store.client.search_experiments()]
    clauses = [c for c in (filter_string, f"tags.pipeline = '{pipeline}'" if pipeline else "") if c]
    try:
        runs = store.client.search_runs(
            experiments,
            " and ".join(clauses),
            max_results=max(top * 20, 1000),
            order_by=["attributes.start_time DESC"],
        )
    except MlflowException as exc:
        raise UserError(
            f"filter={filter_string!r} is not allowed: {exc.message.splitlines()[0]} (MLflow's search "
            'syntax, e.g. "metrics.safety_rate < 1" or "params.planner.n_samples = \'50\'")'
        ) from None
    records = []
    for run in runs:
        tags = run.data.tags
        if PARENT_TAG in tags and not children:
            continue
        started = _dt.datetime.fromtimestamp(
            run.info.start_time / 1000, _dt.timezone.utc
        ).isoformat(timespec="seconds")
        commit = tags.get("commit", "")[:10] + ("+dirty" if tags.get("dirty") == "true" else "")
        records.append(
            {
                "run_id": run.info.run_id,
                "name": run.info.run_name,
                "pipeline": tags.get("pipeline", ""),
                "status": run.info.status,
                "started_utc": started,
                "commit": commit,
                "overrides": tags.get("overrides", ""),
                "headline": _headline(run.data.metrics),
                "run_dir": tags.get("run_dir", ""),
            }
        )
        if len(records) >= top:
            break
    return pd.DataFrame(
        records,
        columns=[
            "run_id",
            "name",
            "pipeline",
            "status",
            "started_utc",
            "commit",
            "overrides",
            "headline",
            "run_dir",
        ],
    )


def resolve_run(ref: str, uri: str) -> Path:
    """A run directory from ``ref``: a directory, or an MLflow run id (its ``run_dir`` tag)."""
    if Path(ref).is_dir():
        return Path(ref)
    if not re.fullmatch(r"[0-9a-f]{32}", ref):
        raise UserError(
            f"run {ref!r} is not allowed: expected a finished run directory (with manifest.json) or an "
            "MLflow run id (32 hex digits; python -m pipelines.runs lists them)"
        )
    from mlflow.exceptions import MlflowException

    store = open_store(uri, must_exist=True)
    try:
        run = store.client.get_run(ref)
    except MlflowException:
        raise UserError(
            f"run {ref!r} is not allowed: expected a run directory or a run id of the store at "
            f"{store.uri} (python -m pipelines.runs lists them)"
        ) from None
    run_dir = run.data.tags.get("run_dir")
    if not run_dir or not Path(run_dir).is_dir():
        raise UserError(
            f"run {ref!r} is not allowed: its run directory {run_dir!r} is not on this machine"
        )
    return Path(run_dir)


def _main_table(run_dir: Path, pipeline: str) -> pd.DataFrame:
    table = main_table(run_dir, pipeline)
    if table is None:
        raise UserError(
            f"run={str(run_dir)!r} is not allowed: it has no {MAIN_TABLES[pipeline][0]}"
        )
    return table


def compare(run_dirs: list[Path]) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(the runs, their results with paired differences against the first run, the config keys that differ).

    Results: one row per run and table row (planner, p1, N_s...): safety rate, average and final speed,
    and, where the run shares episodes with the first (same seed, same episode ids), the mean paired
    difference run - first with its 95 % interval over those episodes.
    """
    found = [read_manifest(d) for d in run_dirs]
    for run_dir, manifest in zip(run_dirs, found):
        if manifest is None:
            raise UserError(
                f"run={str(run_dir)!r} is not allowed: expected a finished run directory with manifest.json"
            )
    manifests = [m for m in found if m is not None]
    pipelines = {m["pipeline"] for m in manifests}
    if len(pipelines) > 1 or not pipelines <= set(MAIN_TABLES):
        raise UserError(
            f"runs of pipelines {sorted(pipelines)} are not allowed together: compare runs of one "
            f"pipeline from {', '.join(MAIN_TABLES)}"
        )
    pipeline = pipelines.pop()
    keys = MAIN_TABLES[pipeline][1]
    labels = [chr(ord("A") + i) if i < 26 else f"R{i}" for i in range(len(run_dirs))]
    runs = pd.DataFrame(
        {
            "label": labels,
            "run": [str(d) for d in run_dirs],
            "commit": [((m.get("git") or {}).get("commit") or "")[:10] for m in manifests],
            "overrides": [" ".join(m.get("overrides") or []) for m in manifests],
        }
    )
    reference = _episodes(run_dirs[0])
    frames = []
    for label, run_dir, manifest in zip(labels, run_dirs, manifests):
        table = _main_table(run_dir, pipeline)
        table = table[[k for k in keys if k in table] + SHOWN_METRICS].copy()
        shared = manifest["config"].get("seed") == manifests[0]["config"].get("seed")
        episodes = _episodes(run_dir) if shared and label != labels[0] else None
        paired = [
            _paired(episodes, reference, row, keys) if episodes is not None else {}
            for row in table.to_dict("records")
        ]
        table = pd.concat(
            [table.reset_index(drop=True), pd.DataFrame(paired, index=range(len(table)))], axis=1
        )
        table.insert(0, "run", label)
        frames.append(table)
    configs = [m["config"] for m in manifests]
    differing = pd.DataFrame(
        [{"key": key, **dict(zip(labels, values))} for key, values in spread(configs)],
        columns=["key", *labels],
    )
    return runs, pd.concat(frames, ignore_index=True), differing


def _episodes(run_dir: Path) -> pd.DataFrame | None:
    path = run_dir / "episodes.parquet"
    return pd.read_parquet(path) if path.is_file() else None


def _paired(
    episodes: pd.DataFrame, reference: pd.DataFrame | None, row: dict[str, Any], keys: list[str]
) -> dict[str, float]:
    """The paired differences of one table row against the same row of the reference run."""
    if reference is None:
        return {}

    def select(frame: pd.DataFrame) -> pd.DataFrame:
        mask = pd.Series(True, index=frame.index)
        for key in keys:
            if key in frame and key in row:
                mask &= frame[key] == row[key]
        return frame[mask].set_index("episode").sort_index()

    values, base = select(episodes), select(reference)
    common = values.index.intersection(base.index)
    if common.empty:
        return {}
    values, base = values.loc[common], base.loc[common]
    out = {
        "paired_episodes": float(len(common)),
        "safety_rate_diff": float(values["safe"].mean() - base["safe"].mean()),
    }
    out.update(paired_columns(values, base))
    return out
