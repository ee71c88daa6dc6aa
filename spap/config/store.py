"""Register the schemas with Hydra's ConfigStore (each YAML names its schema in ``defaults``).

Planner and prediction configs name no schema: their class's ``config_class`` types them (``spap.config.plugins``)."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from spap.config import pipelines
from spap.config.defaults import DEFAULT_TRACKING_URI
from spap.config.experiments import EXPERIMENTS
from spap.config.pipelines import BenchConfig, ReplayConfig, SweepConfig
from spap.config.schema import (
    AggressivenessConfig,
    BackendConfig,
    ScenarioConfig,
    StressConfig,
    TrackingConfig,
)

GROUP_SCHEMAS = {
    ("scenario", "scenario_schema"): ScenarioConfig,
    ("aggressiveness", "aggressiveness_schema"): AggressivenessConfig,
    ("stress", "stress_schema"): StressConfig,
    ("backend", "backend_schema"): BackendConfig,
    ("tracking", "tracking_schema"): TrackingConfig,
}
PRIMARY_SCHEMAS = {
    "sweep_schema": SweepConfig,
    "replay_schema": ReplayConfig,
    "bench_schema": BenchConfig,
    **{f"{name}_schema": getattr(pipelines, e.schema) for name, e in EXPERIMENTS.items()},
}


def register_configs() -> None:
    """Store every schema under its group, and the resolvers the configs use; idempotent."""
    OmegaConf.register_new_resolver(
        "spap.default_tracking_uri", lambda: DEFAULT_TRACKING_URI, replace=True
    )
    store = ConfigStore.instance()
    for (group, name), node in GROUP_SCHEMAS.items():
        store.store(group=group, name=name, node=node)
    for name, node in PRIMARY_SCHEMAS.items():
        store.store(name=name, node=node)
