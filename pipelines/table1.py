"""Table I: every planner on the same episodes, next to the paper's numbers.

    python -m pipelines.table1 [episodes=N] [seed=0] [n_jobs=2] [any scenario/prediction/planner key] hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("table1")


if __name__ == "__main__":
    main()
