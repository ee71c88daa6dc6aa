"""A finished run's config, rebuilt as typed schemas from what the run saved (for replay)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import OmegaConf

from spap.config.pipelines import SweepConfig
from spap.config.schema import (
    AggressivenessConfig,
    BackendConfig,
    PredictionConfig,
    ScenarioConfig,
    StressConfig,
    TrackingConfig,
)
from spap.errors import UserError

# runs saved before prediction configs named a class used the paper's
LEGACY_PREDICTION = PredictionConfig._target_

GROUP_SCHEMAS = {
    "scenario": ScenarioConfig,
    "aggressiveness": AggressivenessConfig,
    "stress": StressConfig,  # runs saved before it existed ran unperturbed: its defaults
    "backend": BackendConfig,
    "tracking": TrackingConfig,
}
# groups typed by the class their _target_ names (SweepConfig does it)
CLASS_TYPED = ("planner", "prediction")


def saved_config(run_dir: Path) -> Any:
    """The run's resolved config: from its manifest.json (every finished run), else Hydra's .hydra/config.yaml."""
    manifest = Path(run_dir) / "manifest.json"
    if manifest.is_file():
        return OmegaConf.create(json.loads(manifest.read_text())["config"])
    hydra_saved = Path(run_dir) / ".hydra" / "config.yaml"
    if hydra_saved.is_file():
        saved = OmegaConf.load(hydra_saved)
        # interpolations such as ${scenario.desired_speed} need the whole tree
        OmegaConf.resolve(saved)
        return saved
    raise UserError(
        f"run={str(run_dir)!r} is not allowed: expected a finished run directory with manifest.json "
        f"(none found)"
    )


def read_episodes(run_dir: Path) -> pd.DataFrame:
    """A finished run's ``episodes.parquet``; a UserError naming ``run`` when there is none."""
    table = Path(run_dir) / "episodes.parquet"
    if not table.is_file():
        raise UserError(
            f"run={str(run_dir)!r} is not allowed: expected a finished run directory with "
            f"episodes.parquet (none found)"
        )
    return pd.read_parquet(table)


def _typed(schema: type, node: Any) -> Any:
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), node))


def sweep_config_from_saved(run_dir: Path) -> SweepConfig:
    """The run's SweepConfig, rebuilt group by group with each group's schema (the planner's from its class)."""
    saved = saved_config(run_dir)
    top = {k: saved[k] for k in saved if k not in (*CLASS_TYPED, *GROUP_SCHEMAS)}
    # a group the run did not save (its tracking, in runs made before tracking existed) gets its defaults
    groups = {
        name: _typed(schema, saved[name] if name in saved else {})
        for name, schema in GROUP_SCHEMAS.items()
    }
    prediction = (
        saved.prediction
        if "_target_" in saved.prediction
        else {**saved.prediction, "_target_": LEGACY_PREDICTION}
    )
    settings: dict[str, Any] = {
        **groups,
        **{k: OmegaConf.to_object(v) if OmegaConf.is_config(v) else v for k, v in top.items()},
    }
    return SweepConfig(planner=saved.planner, prediction=prediction, **settings)
