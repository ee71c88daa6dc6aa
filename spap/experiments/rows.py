"""An experiment is a list of rows; each row is a sweep (one planner, one setting) in ``DIR/rows/<key>``.

Every row reuses the sweep pipeline, so rows get its resume, failure handling,
recordings and manifest; the experiment then concatenates the rows' episodes
into ``DIR/episodes.parquet`` (simulate once) and renders its tables from that
file (render many). All rows use the same seed, hence the same episodes.
"""

from __future__ import annotations

import copy
import functools
import json
import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf, open_dict

from spap.config.compose import compose_config
from spap.config.paths import user_searchpath
from spap.config.pipelines import SweepConfig
from spap.config.typed import plain, to_schema
from spap.errors import ConfigError
from spap.sweep.chunks import results_defining
from spap.sweep.pipeline import run as run_sweep
from spap.sweep.pipeline import validate

log = logging.getLogger(__name__)

ROWS_DIR = "rows"
SHARED_GROUPS = ("scenario", "prediction", "aggressiveness", "stress", "backend", "tracking")
SHARED_KEYS = ("episodes", "seed", "n_jobs", "progress", "record", "record_cap", "on_failure")


@dataclass(frozen=True)
class Row:
    """One sweep of an experiment."""

    key: str  # directory name under rows/
    planner: str  # planner config name, e.g. spap
    # columns added to the row's episodes, e.g. n_samples
    labels: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)  # scenario keys set for this row
    planner_keys: dict[str, Any] = field(default_factory=dict)  # planner keys set for this row
    # this row's own prediction config (conf/prediction/NAME.yaml); None: the experiment's
    prediction: str | None = None
    # prediction keys set for this row
    prediction_keys: dict[str, Any] = field(default_factory=dict)
    stress: dict[str, Any] = field(default_factory=dict)  # stress keys set for this row


def sweep_of(planner: str, prediction: str | None = None) -> DictConfig:
    """A fresh copy of the sweep config with ``planner=<planner>`` (and ``prediction=<prediction>``), composed
    once per process: an experiment asks for each of its rows' configs several times, and a composition
    costs ~0.2 s."""
    return copy.deepcopy(_composed_sweep(planner, prediction, tuple(user_searchpath())))


@functools.cache
def _composed_sweep(
    planner: str, prediction: str | None, searchpath: tuple[str, ...]
) -> DictConfig:
    overrides = [f"planner={planner}", *([f"prediction={prediction}"] if prediction else [])]
    return compose_config("sweep", overrides)


def row_config(experiment: DictConfig, row: Row) -> DictConfig:
    """The sweep config of ``row``: the experiment's groups and settings, the row's planner and keys."""
    cfg = sweep_of(row.planner, row.prediction)
    for group in SHARED_GROUPS:
        if group == "prediction" and row.prediction is not None:
            continue
        values = plain(experiment[group])
        # the experiment's model, whichever it is (a user's has keys of its own)
        if group == "prediction":
            cfg.prediction = OmegaConf.create(values)
            continue
        for key, value in values.items():
            cfg[group][key] = value
    for key in SHARED_KEYS:
        cfg[key] = experiment[key]
    for key, value in row.scenario.items():
        cfg.scenario[key] = value
    for key, value in row.prediction_keys.items():
        cfg.prediction[key] = value
    for key, value in row.stress.items():
        cfg.stress[key] = value
    for key, value in {**plain(experiment.planner, resolve=False), **row.planner_keys}.items():
        if key in cfg.planner:
            cfg.planner[key] = value
    return cfg


def row_sweep_config(experiment: DictConfig, row: Row) -> SweepConfig:
    """The typed (checked) sweep config of ``row``."""
    return to_schema(row_config(experiment, row))


def check_planner_keys(experiment: DictConfig, rows: list[Row]) -> None:
    """Every ``planner.KEY`` override must be a key of at least one row's planner."""
    known: set[str] = set()
    for planner in sorted({row.planner for row in rows}):
        known.update(sweep_of(planner).planner.keys())
    for key, value in plain(experiment.planner, resolve=False).items():
        if key not in known:
            names = ", ".join(sorted({row.planner for row in rows}))
            raise ConfigError(
                f"planner.{key}",
                value,
                f"a key of the rows' planners ({names}): "
                f"{', '.join(sorted(k for k in known if not k.startswith('_')))}",
            )


def validate_rows(experiment: DictConfig, rows: list[Row]) -> None:
    """Compose and check every row's sweep config (bad input fails before any simulation)."""
    check_planner_keys(experiment, rows)
    for row in rows:
        validate(row_config(experiment, row))


def _finished(row_dir: Path, cfg: DictConfig) -> bool:
    """A row directory holding the finished results of exactly this config."""
    manifest = row_dir / "manifest.json"
    if not (manifest.is_file() and (row_dir / "episodes.parquet").is_file()):
        return False
    saved = json.loads(manifest.read_text())["config"]
    current = json.loads(json.dumps(plain(cfg), default=str))
    return results_defining(saved) == results_defining(current)


def run_rows(
    experiment: DictConfig,
    rows: list[Row],
    run_dir: Path,
    resume_command: str,
    simulator: str = "sumo",
) -> Iterator[pd.DataFrame]:
    """Run (or, with resume, reuse) each row; yields each row's episodes with its label columns."""
    resume = bool(experiment.resume)
    for index, row in enumerate(rows, start=1):
        row_dir = run_dir / ROWS_DIR / row.key
        cfg = row_config(experiment, row)
        label = ", ".join(f"{k}={v}" for k, v in row.labels.items())
        title = f"[{index}/{len(rows)}] {cfg.planner.display_name}{f' ({label})' if label else ''}"
        if resume and _finished(row_dir, cfg):
            log.info("%s: finished earlier, reused from %s", title, row_dir)
        else:
            log.info("%s: %d episodes -> %s", title, cfg.episodes, row_dir)
            with open_dict(cfg):
                cfg.resume = resume and (row_dir / "chunks" / "config.json").is_file()
            run_sweep(
                cfg,
                row_dir,
                [f"planner={row.planner}"],
                simulator=simulator,
                resume_command=resume_command,
            )
        episodes = pd.read_parquet(row_dir / "episodes.parquet")
        for key, value in row.labels.items():
            episodes[key] = value
        yield episodes
