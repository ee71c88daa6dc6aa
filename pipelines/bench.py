"""Benchmarks (DESIGN 7): per-planner decision and episode times in SUMO, time against N_s, two workers vs one.

    python -m pipelines.bench [decision_episodes=40] [speedup_episodes=400] hydra.run.dir=DIR   -> DIR/bench.json
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from spap.bench import run, validate
from spap.cli import hydra_output_dir, precheck, task_overrides, user_errors
from spap.config.store import register_configs
from spap.experiments.cli import planner_key

register_configs()


@hydra.main(config_path="../conf", config_name="bench", version_base="1.3")
def _main(cfg: DictConfig) -> None:
    overrides = task_overrides()
    with user_errors(overrides):
        run(cfg, hydra_output_dir(), overrides)


def main() -> None:
    """Check the command line, then hand over to Hydra."""
    sys.argv = [sys.argv[0], *map(planner_key, sys.argv[1:])]
    precheck("bench", sys.argv[1:], validate=validate)
    _main()


if __name__ == "__main__":
    main()
