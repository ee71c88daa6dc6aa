"""Fixtures that compose the real config tree under conf/ (with smoke-sized overrides)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from spap.cli import CONF_DIR, to_schema
from spap.config.store import register_configs

ROOT = Path(__file__).resolve().parent.parent
register_configs()


def compose_config(name: str = "sweep", overrides: list[str] | None = None) -> DictConfig:
    """The config ``name`` composed from conf/ with ``overrides``."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(name, overrides=list(overrides or []))


def typed(name: str = "sweep", overrides: list[str] | None = None):  # type: ignore[no-untyped-def]
    """The schema object of a composed config."""
    return to_schema(compose_config(name, overrides))


def run_cli(module: str, *args: str, cwd: Path = ROOT, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """Run ``python -m module args`` as a user would."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture
def scenario():  # type: ignore[no-untyped-def]
    """The default scenario schema."""
    return typed().scenario


@pytest.fixture
def aggressiveness():  # type: ignore[no-untyped-def]
    return typed().aggressiveness


@pytest.fixture
def sweep_cfg():  # type: ignore[no-untyped-def]
    """A composer of smoke-scale sweep configs: sweep_cfg('planner=idm3', ...)."""
    def _make(*overrides: str) -> DictConfig:
        return compose_config("sweep", ["episodes=20", "n_jobs=1", "progress=false", *overrides])

    return _make


def to_yaml(cfg: DictConfig) -> str:
    return OmegaConf.to_yaml(cfg)
