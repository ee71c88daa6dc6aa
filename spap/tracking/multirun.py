"""A Hydra multirun (``-m``) as one table and one parent run.

``MultirunTracking`` is a Hydra callback (named in every pipeline's ``hydra.callbacks``): before the
jobs it starts the multirun's parent run (its jobs log as its children), after them it writes
``multirun_summary.csv`` in the multirun's folder (one row per job and table row, the swept keys as
columns) and a manifest.json, then finishes the parent run with both as artifacts. Without tracking
the summary is still written.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from spap.config.typed import plain
from spap.sweep.manifest import RunStart, build_manifest, run_start
from spap.sweep.outputs import atomic_write_text, write_json
from spap.tracking.content import main_table, override_values, read_manifest
from spap.tracking.session import PARENT_ENV, Session, tracking_settings
from spap.tracking.warm import start_warm_agent, stop_warm_agent

log = logging.getLogger(__name__)

SUMMARY_FILE = "multirun_summary.csv"
PIPELINE = "multirun"


def job_dirs(sweep_dir: Path) -> list[Path]:
    """The multirun's finished job folders (``0``, ``1``, ...), in job order."""
    found = [
        p for p in Path(sweep_dir).iterdir() if p.is_dir() and p.name.isdigit() and read_manifest(p)
    ]
    return sorted(found, key=lambda p: int(p.name))


def summary_table(jobs: list[Path]) -> pd.DataFrame:
    """One row per job and row of its main table: job, the keys the jobs differ in, the table's columns."""
    manifests = [read_manifest(d) or {} for d in jobs]  # a job that wrote none: its row stays empty
    values = [override_values(list(m.get("overrides") or [])) for m in manifests]
    keys = sorted({k for v in values for k in v})
    swept = [k for k in keys if len({v.get(k) for v in values}) > 1]
    frames = []
    for job_dir, manifest, overrides in zip(jobs, manifests, values):
        pipeline = manifest.get("pipeline")
        table = main_table(job_dir, pipeline) if pipeline else None
        table = table if table is not None else pd.DataFrame([{}])
        table.insert(0, "pipeline", pipeline)
        # a swept key the table has too (planner) shows as override.KEY
        for position, key in enumerate(swept):
            table.insert(
                position, key if key not in table.columns else f"override.{key}", overrides.get(key)
            )
        table.insert(0, "job", int(job_dir.name))
        table["run_dir"] = str(job_dir)
        frames.append(table)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["job"])


def write_summary(
    sweep_dir: Path,
    config: dict[str, Any] | None = None,
    overrides: list[str] | None = None,
    start: RunStart | None = None,
) -> Path:
    """Write ``multirun_summary.csv`` and a manifest.json (pipeline multirun, its jobs, ``start``: when the
    multirun began) in ``sweep_dir``."""
    sweep_dir = Path(sweep_dir)
    jobs = job_dirs(sweep_dir)
    atomic_write_text(sweep_dir / SUMMARY_FILE, summary_table(jobs).to_csv(index=False))
    write_json(
        sweep_dir / "manifest.json",
        build_manifest(
            PIPELINE,
            config or {},
            overrides or [],
            start or run_start(),
            jobs=[d.name for d in jobs],
        ),
    )
    return sweep_dir / SUMMARY_FILE


class MultirunTracking(Callback):
    """Hydra callback: the multirun's parent run, then its summary table."""

    def __init__(self) -> None:
        self.session: Session | None = None
        self.start: RunStart | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self.start = run_start()
        settings = tracking_settings(config)
        if settings is None:
            return
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        self.session = Session(
            settings,
            PIPELINE,
            _job_part(config),
            sweep_dir,
            list(config.hydra.overrides.task),
            continue_run=False,
            experiment=str(config.hydra.job.name),
        )  # beside its jobs
        start_warm_agent()  # the first job's
        run_id = self.session.wait_started()
        if run_id is not None:
            os.environ[PARENT_ENV] = json.dumps({"uri": settings["uri"], "run_id": run_id})

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        os.environ.pop(PARENT_ENV, None)
        stop_warm_agent()
        try:
            path = write_summary(
                sweep_dir, _job_part(config), list(config.hydra.overrides.task), self.start
            )
            log.info("multirun summary (one row per job and planner): %s", path)
        except (OSError, ValueError, KeyError) as exc:  # the jobs' results stand on their own
            log.warning("could not write %s in %s: %s", SUMMARY_FILE, sweep_dir, exc)
        if self.session is not None:
            self.session.finish("FINISHED")
            self.session = None


def _job_part(config: DictConfig) -> dict[str, Any]:
    """The config without Hydra's own node, resolved."""
    part = OmegaConf.masked_copy(config, [str(k) for k in config if k != "hydra"])
    return plain(part)
