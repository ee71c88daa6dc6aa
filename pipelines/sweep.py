"""Run one planner over many episodes in SUMO.

python -m pipelines.sweep planner=spap episodes=1000 seed=0 n_jobs=2 hydra.run.dir=DIR
"""

from __future__ import annotations

from spap.cli import hydra_command
from spap.sweep.pipeline import run, validate


def main() -> None:
    hydra_command("sweep", validate, run)


if __name__ == "__main__":
    main()
