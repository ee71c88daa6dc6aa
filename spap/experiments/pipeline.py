"""Run an experiment (its rows, then its tables) or re-render a finished one; tests call these directly."""

from __future__ import annotations

import importlib
import json
import logging
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from types import ModuleType
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from spap.config.experiments import EXPERIMENTS
from spap.config.typed import plain, to_schema
from spap.errors import UserError
from spap.experiments.claims import report, unchecked
from spap.experiments.rows import ROWS_DIR, Row, run_rows, validate_rows
from spap.sweep.lock import RunLock
from spap.sweep.manifest import build_manifest, run_start
from spap.sweep.outputs import (
    FAILURES_FILE,
    atomic_write_parquet,
    atomic_write_text,
    read_failures,
    write_json,
)

log = logging.getLogger(__name__)


def experiment_module(name: str) -> ModuleType:
    """The module that makes experiment ``name``'s rows and renders its tables (spap.config.experiments)."""
    return importlib.import_module(f"spap.experiments.{EXPERIMENTS[name].module}")


def validator(name: str) -> Callable[[DictConfig], Any]:
    """The check run before any simulation: the typed config and every row's sweep config."""

    def check(cfg: DictConfig) -> Any:
        typed = to_schema(cfg)
        validate_rows(cfg, experiment_module(name).rows(cfg))
        return typed

    return check


def run(
    name: str,
    cfg: DictConfig,
    run_dir: Path,
    overrides: list[str] | None = None,
    simulator: str = "sumo",
) -> Path:
    """Simulate every row of experiment ``name``; write episodes.parquet, manifest.json, its tables, claims.md."""
    validator(name)(cfg)
    with RunLock(Path(run_dir), name):
        return _run(name, cfg, Path(run_dir), overrides, simulator)


def _run(
    name: str, cfg: DictConfig, run_dir: Path, overrides: list[str] | None, simulator: str
) -> Path:
    module = experiment_module(name)
    start = run_start()
    rows = module.rows(cfg)
    shown = " ".join(o for o in overrides or [] if not o.startswith("resume="))
    resume_command = (
        f"python -m pipelines.{name} {shown} resume=true hydra.run.dir={run_dir}".replace("  ", " ")
    )
    episodes = pd.concat(
        list(run_rows(cfg, rows, run_dir, resume_command, simulator)), ignore_index=True
    )
    atomic_write_parquet(run_dir / "episodes.parquet", episodes)
    failed = _gather_failures(run_dir, rows)
    # an experiment's own measurements after its rows (Table II: timing, sampling check)
    measure = getattr(module, "measure", None)
    if measure is not None:
        measure(cfg, rows, run_dir, simulator)
    row_dirs = [f"{ROWS_DIR}/{row.key}" for row in rows]
    rows_wall_s = sum(
        json.loads((run_dir / d / "manifest.json").read_text())["wall_time_s"] for d in row_dirs
    )
    manifest = build_manifest(
        name,
        plain(cfg),
        overrides or [],
        start,
        n_jobs=cfg.n_jobs,
        episodes=cfg.episodes,
        simulator=simulator,
        rows=row_dirs,
        rows_wall_time_s=round(rows_wall_s, 3),
        failed_episodes=failed,
    )
    write_json(run_dir / "manifest.json", manifest)
    log.info("%s", render(run_dir))
    log.info("results in %s", run_dir)
    return run_dir


def _gather_failures(run_dir: Path, rows: list[Row]) -> int:
    """The rows' failed episodes (on_failure=carry_on), with their rows' labels, in ``run_dir/failures.csv``
    (removed when none failed); their count."""
    frames = []
    for row in rows:
        failed = read_failures(run_dir / ROWS_DIR / row.key)
        for key, value in row.labels.items():
            failed[key] = value
        if not failed.empty:
            frames.append(failed)
    failures = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if failures.empty:
        (run_dir / FAILURES_FILE).unlink(missing_ok=True)
    else:
        atomic_write_text(run_dir / FAILURES_FILE, failures.to_csv(index=False))
        log.warning(
            "%d episode(s) failed and are missing from every table: no claim holds over this run (%s)",
            len(failures),
            run_dir / FAILURES_FILE,
        )
    return len(failures)


def render(run_dir: Path) -> str:
    """Rebuild a finished experiment's tables, figure and claims (claims.md, claims.json) from its
    episodes.parquet (no simulation); returns the tables and claims as Markdown."""
    run_dir = Path(run_dir)
    manifest_path = run_dir / "manifest.json"
    if not (manifest_path.is_file() and (run_dir / "episodes.parquet").is_file()):
        raise UserError(
            f"run={str(run_dir)!r} is not allowed: expected a finished experiment directory with "
            "manifest.json and episodes.parquet"
        )
    manifest = json.loads(manifest_path.read_text())
    name = manifest.get("pipeline")
    if name not in EXPERIMENTS:
        raise UserError(
            f"run={str(run_dir)!r} is not allowed: it is a {name!r} run; render rebuilds "
            f"{', '.join(EXPERIMENTS)} runs"
        )
    text, claims = experiment_module(name).render(
        run_dir, pd.read_parquet(run_dir / "episodes.parquet"), manifest["config"], name
    )
    failures = read_failures(run_dir)
    if not failures.empty:  # the tables above are over the episodes that ran; no claim can hold
        claims = unchecked(claims, failures)
        text = (
            f"**{len(failures)} episode(s) failed and are missing from every table below** "
            f"({FAILURES_FILE}).\n\n{text}"
        )
    claims_text = report(EXPERIMENTS[name].claims_title, claims)
    atomic_write_text(run_dir / "claims.md", claims_text)
    atomic_write_text(
        run_dir / "claims.json", json.dumps([asdict(claim) for claim in claims], indent=2) + "\n"
    )
    return f"{text}\n{claims_text}"
