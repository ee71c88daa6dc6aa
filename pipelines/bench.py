"""Benchmarks (docs/targets.md): per-planner decision and episode times in SUMO, time against N_s, two workers vs one.

python -m pipelines.bench [episodes=40] [speedup_episodes=400] hydra.run.dir=DIR   -> DIR/bench.json
"""

from __future__ import annotations

from spap.cli import hydra_command, planner_key
from spap.tools.bench import run, validate


def main() -> None:
    hydra_command("bench", validate, run, rewrite=planner_key)


if __name__ == "__main__":
    main()
