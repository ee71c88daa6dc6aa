"""Fig. 2: safety rate and average speed of every planner against p1 (p3 = 0.2).

    python -m pipelines.figure_p1 [episodes=N] [seed=0] [n_jobs=2]
        [any scenario/prediction/planner key] hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("figure_p1")


if __name__ == "__main__":
    main()
