"""Compose a config the way a command does: spap's configs and the user's search path."""

from __future__ import annotations

from omegaconf import DictConfig

from spap.config.paths import CONF_DIR, searchpath_overrides


def compose_config(config_name: str, overrides: list[str]) -> DictConfig:
    """``config_name`` composed with ``overrides`` and the user's ``hydra.searchpath`` (inside a running Hydra
    job or outside one)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from spap.config.store import register_configs

    register_configs()
    full = [*overrides, *searchpath_overrides()]
    if GlobalHydra.instance().is_initialized():
        return compose(config_name, overrides=full)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name, overrides=full)
