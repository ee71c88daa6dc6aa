"""Re-simulate one episode of a finished run, bit for bit, with a rerun recording.

    python -m pipelines.replay run=DIR episode=K [planner=spap] hydra.run.dir=OUT
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from spap.config.pipelines import ReplayConfig
from spap.episode.recording import recording_path
from spap.episode.simulate import check_reproduced, simulate_episode
from spap.episode.worker import worker_simulator
from spap.errors import UserError
from spap.planners.base import build_planner
from spap.sweep.outputs import atomic_write_text
from spap.sweep.saved import sweep_config_from_saved

log = logging.getLogger(__name__)


def replay_schema(cfg: DictConfig) -> ReplayConfig:
    """The typed replay config; ``planner`` (a planner group node when given) becomes its name."""
    node = cfg.get("planner")
    name = OmegaConf.select(node, "name") if OmegaConf.is_config(node) else node
    cfg = cfg.copy()
    cfg.planner = name
    return OmegaConf.to_object(cfg)


def _row(run_dir: Path, episode: int, display_name: str) -> dict[str, Any]:
    table = run_dir / "episodes.parquet"
    if not table.is_file():
        raise UserError(f"run={str(run_dir)!r} is not allowed: expected a finished run directory with "
                        f"episodes.parquet (none found)")
    episodes = pd.read_parquet(table)
    rows = episodes[(episodes["episode"] == episode) & (episodes["planner"] == display_name)]
    if rows.empty:
        ids = episodes.loc[episodes["planner"] == display_name, "episode"]
        raise UserError(f"episode={episode} is not allowed: expected an episode id of run {run_dir} "
                        f"({ids.min()}..{ids.max()})")
    return rows.iloc[0].to_dict()


def run(config: ReplayConfig, out_dir: Path) -> dict[str, Any]:
    """Replay, write ``<planner>_ep<K>.rrd`` and ``episode.json`` to ``out_dir``; return the metrics."""
    run_dir = Path(config.run)
    if not run_dir.is_dir():
        raise UserError(f"run={config.run!r} is not allowed: expected an existing run directory")
    sweep = sweep_config_from_saved(run_dir)
    if config.planner is not None and config.planner != sweep.planner.name:
        raise UserError(f"planner={config.planner!r} is not allowed: run {run_dir} ran {sweep.planner.name!r}")
    row = _row(run_dir, config.episode, sweep.planner.display_name)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = recording_path(out_dir, sweep.planner.name, config.episode)
    planner = build_planner(sweep.planner, sweep.scenario)
    metrics = simulate_episode(sweep, config.episode, planner, worker_simulator("sumo", sweep.scenario, sweep.seed),
                               record_to=path).metrics
    portable = {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in metrics.items()}  # NaN -> null
    atomic_write_text(out_dir / "episode.json", json.dumps(portable, indent=2, default=_json_default,
                                                           allow_nan=False) + "\n")
    check_reproduced(row, metrics)
    log.info("episode %d of %s replayed: safe=%s, average speed %.2f m/s, identical to the run's row",
             config.episode, run_dir, metrics["safe"], metrics["average_speed"])
    log.info("open it with: rerun %s", path)
    return metrics


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
