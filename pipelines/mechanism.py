"""Where SPAP's lead comes from: paired ablations at each reward horizon (conf/experiment/mechanism.yaml).

    python -m pipelines.mechanism [episodes=N] [seed=0] [n_jobs=2]
        [any scenario/prediction/planner key] hydra.run.dir=DIR

Re-render a finished run without simulating: python -m pipelines.render run=DIR
"""

from __future__ import annotations

from spap.cli import experiment_command


def main() -> None:
    experiment_command("mechanism")


if __name__ == "__main__":
    main()
