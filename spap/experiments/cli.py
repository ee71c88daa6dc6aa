"""The command line of the experiment pipelines (``python -m pipelines.table1`` and the others)."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from spap.cli import CONF_DIR, hydra_output_dir, precheck, task_overrides, user_errors
from spap.config.store import register_configs
from spap.experiments.pipeline import run, validator


def planner_key(arg: str) -> str:
    """``planner.KEY=V`` sets a key of the rows' planners; the experiment's ``planner`` node starts empty,
    so Hydra needs it as ``++planner.KEY=V``."""
    return f"++{arg}" if arg.startswith("planner.") else arg


def main(name: str) -> None:
    """Check the command line, then run experiment ``name`` under Hydra."""
    register_configs()
    argv = [planner_key(arg) for arg in sys.argv[1:]]
    sys.argv = [sys.argv[0], *argv]
    config_name = f"experiment/{name}"
    precheck(config_name, argv, validate=validator(name))

    @hydra.main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")
    def _main(cfg: DictConfig) -> None:
        overrides = task_overrides()
        with user_errors(overrides):
            run(name, cfg, hydra_output_dir(), overrides)

    _main()
