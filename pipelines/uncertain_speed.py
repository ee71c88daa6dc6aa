"""Paired measurements under scenario=uncertain_speed (conf/experiment/uncertain_speed.yaml, ours): the N_s
effect against the width of S's parameter box, true against uniform route probabilities, SPAP against MPC.

    python -m pipelines.uncertain_speed [episodes=N] [seed=0] [n_jobs=2] [any scenario/prediction/planner key] \
        hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("uncertain_speed")


if __name__ == "__main__":
    main()
