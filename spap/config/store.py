"""Register the schemas with Hydra's ConfigStore (each group YAML names its schema in ``defaults``)."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore

from spap.config.schema import (AggressivenessConfig, BackendConfig, FigureP1Config, IdmPlannerConfig,
                                PredictionConfig, ScenarioConfig, SweepConfig, Table1Config, Table2Config)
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
    from spap.bench import BenchConfig  # imports the planners and the sweep machinery

    for name, node in (("bench_schema", BenchConfig), ("table1_schema", Table1Config), ("figure_p1_schema", FigureP1Config),
                       ("table2_schema", Table2Config)):
        store.store(name=name, node=node)
