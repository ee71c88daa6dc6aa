"""Re-simulate episode K of a finished run, bit for bit, and record it for the rerun viewer.

python -m pipelines.replay run=DIR episode=K [planner=spap] hydra.run.dir=OUT
"""

from __future__ import annotations

from spap.cli import hydra_command
from spap.tools.replay import job, replay_schema


def main() -> None:
    hydra_command("replay", replay_schema, job)


if __name__ == "__main__":
    main()
