"""Typed configs of a finished run, rebuilt from what it saved (for replay)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hydra.utils import get_class
from omegaconf import OmegaConf

from spap.config.schema import (AggressivenessConfig, BackendConfig, PredictionConfig, ScenarioConfig,
                                SweepConfig)
from spap.errors import UserError


def saved_config(run_dir: Path) -> Any:
    """The run's resolved config: from its manifest.json (every finished run), else Hydra's .hydra/config.yaml."""
    manifest = Path(run_dir) / "manifest.json"
    if manifest.is_file():
        return OmegaConf.create(json.loads(manifest.read_text())["config"])
    hydra_saved = Path(run_dir) / ".hydra" / "config.yaml"
    if hydra_saved.is_file():
        saved = OmegaConf.load(hydra_saved)
        OmegaConf.resolve(saved)  # interpolations such as ${scenario.desired_speed} need the whole tree
        return saved
    raise UserError(f"run={str(run_dir)!r} is not allowed: expected a finished run directory with manifest.json "
                    f"(none found)")


def _typed(schema: type, node: Any) -> Any:
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), node))


def sweep_config_from_saved(run_dir: Path) -> SweepConfig:
    """The run's SweepConfig, rebuilt group by group with each group's schema."""
    saved = saved_config(run_dir)
    planner_cls = get_class(saved.planner._target_)
    top = {k: saved[k] for k in saved if k not in ("scenario", "planner", "prediction", "aggressiveness", "backend")}
    return SweepConfig(
        scenario=_typed(ScenarioConfig, saved.scenario),
        planner=_typed(planner_cls.config_class, saved.planner),
        prediction=_typed(PredictionConfig, saved.prediction),
        aggressiveness=_typed(AggressivenessConfig, saved.aggressiveness),
        backend=_typed(BackendConfig, saved.backend),
        **{k: OmegaConf.to_object(v) if OmegaConf.is_config(v) else v for k, v in top.items()},
    )
