"""Where the guarantee ends: every planner under each perturbation of the theorem's assumptions, at each size
(conf/experiment/stress.yaml, docs/stress.md).

    python -m pipelines.stress [planners=[spap,mpc]] [episodes=N] [selected_perturbations=[actuation_delay]]
        [margin.margins_m=[1,2]] [any scenario/prediction/planner key] hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("stress")


if __name__ == "__main__":
    main()
