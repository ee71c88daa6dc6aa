"""Run one planner over many episodes in SUMO.

    python -m pipelines.sweep planner=spap episodes=1000 seed=0 n_jobs=2 hydra.run.dir=DIR
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from spap.cli import hydra_output_dir, precheck, task_overrides, user_errors
from spap.config.store import register_configs
from spap.sweep.pipeline import run, validate

register_configs()


@hydra.main(config_path="../conf", config_name="sweep", version_base="1.3")
def _main(cfg: DictConfig) -> None:
    overrides = task_overrides()
    with user_errors(overrides):
        run(cfg, hydra_output_dir(), overrides)


def main() -> None:
    """Check the command line, then hand over to Hydra."""
    precheck("sweep", sys.argv[1:], validate=validate)
    _main()


if __name__ == "__main__":
    main()
