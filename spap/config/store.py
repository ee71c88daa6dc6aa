"""Register the schemas with Hydra's ConfigStore (each group YAML names its schema in ``defaults``)."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore

from spap.config.schema import (AggressivenessConfig, BackendConfig, IdmPlannerConfig, PredictionConfig,
                                ScenarioConfig, SweepConfig)
from spap.planners.mpc import MpcPlannerConfig
from spap.planners.spap import SpapPlannerConfig
from spap.replay import ReplayConfig

_SCHEMAS = {
    ("scenario", "scenario_schema"): ScenarioConfig,
    ("planner", "idm_schema"): IdmPlannerConfig,
    ("planner", "spap_schema"): SpapPlannerConfig,
    ("planner", "mpc_schema"): MpcPlannerConfig,
    ("prediction", "prediction_schema"): PredictionConfig,
    ("aggressiveness", "aggressiveness_schema"): AggressivenessConfig,
    ("backend", "backend_schema"): BackendConfig,
}


def register_configs() -> None:
    """Store every schema under its group; idempotent."""
    store = ConfigStore.instance()
    for (group, name), node in _SCHEMAS.items():
        store.store(group=group, name=name, node=node)
    store.store(name="sweep_schema", node=SweepConfig)
    store.store(name="replay_schema", node=ReplayConfig)
