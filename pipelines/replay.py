"""Re-simulate episode K of a finished run, bit for bit, and record it for the rerun viewer.

    python -m pipelines.replay run=DIR episode=K [planner=spap] hydra.run.dir=OUT
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from spap.cli import hydra_output_dir, precheck, task_overrides, user_errors
from spap.config.store import register_configs
from spap.replay import replay_schema, run

register_configs()


@hydra.main(config_path="../conf", config_name="replay", version_base="1.3")
def _main(cfg: DictConfig) -> None:
    with user_errors(task_overrides()):
        run(replay_schema(cfg), hydra_output_dir())


def main() -> None:
    """Check the command line, then hand over to Hydra."""
    precheck("replay", sys.argv[1:], validate=replay_schema)
    _main()


if __name__ == "__main__":
    main()
