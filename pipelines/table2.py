"""Table II: SPAP for N_s in 10, 25, 50, 100, 200, with the time cost per control step.

    python -m pipelines.table2 [episodes=N] [seed=0] [n_jobs=2] [any scenario/prediction/planner key] hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("table2")


if __name__ == "__main__":
    main()
