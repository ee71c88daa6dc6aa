"""Register the schemas with Hydra's ConfigStore (each YAML names its schema in ``defaults``).

Planner and prediction configs name no schema: their class's ``config_class`` types them (``spap.config.plugins``)."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore

from spap.config.pipelines import (
    BenchConfig,
    FigureP1Config,
    MechanismConfig,
    ReplayConfig,
    SweepConfig,
    Table1Config,
    Table2Config,
)
from spap.config.schema import AggressivenessConfig, BackendConfig, ScenarioConfig, TrackingConfig

GROUP_SCHEMAS = {
    ("scenario", "scenario_schema"): ScenarioConfig,
    ("aggressiveness", "aggressiveness_schema"): AggressivenessConfig,
    ("backend", "backend_schema"): BackendConfig,
    ("tracking", "tracking_schema"): TrackingConfig,
}
PRIMARY_SCHEMAS = {
    "sweep_schema": SweepConfig,
    "replay_schema": ReplayConfig,
    "bench_schema": BenchConfig,
    "table1_schema": Table1Config,
    "figure_p1_schema": FigureP1Config,
    "table2_schema": Table2Config,
    "mechanism_schema": MechanismConfig,
    "uncertain_speed_schema": MechanismConfig,
}


def register_configs() -> None:
    """Store every schema under its group; idempotent."""
    store = ConfigStore.instance()
    for (group, name), node in GROUP_SCHEMAS.items():
        store.store(group=group, name=name, node=node)
    for name, node in PRIMARY_SCHEMAS.items():
        store.store(name=name, node=node)
