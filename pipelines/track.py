"""Log a finished run directory into the MLflow tracking store (a run made with tracking=none, or while the
store was down). A directory logged there before continues its run; an experiment's rows and a multirun's
jobs become its child runs.

    python -m pipelines.track run=DIR [tracking.uri=sqlite:///outputs/mlflow.db] [tracking.experiment=NAME]
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import EXIT_RUN_FAILED, fail, key_values, user_errors
from spap.tracking.query import TrackingError, log_run_dir
from spap.tracking.warm import default_uri, mlflow_installed


def main() -> None:
    with user_errors():
        args = key_values(
            sys.argv[1:],
            {"run": None, "tracking.uri": "", "tracking.experiment": ""},
            {
                "run": "a finished run folder (a sweep, an experiment, a multirun, a replay)",
                "tracking.uri": "the store (default: outputs/mlflow.db, spap.config.defaults)",
                "tracking.experiment": "the MLflow experiment (default: the run's pipeline)",
            },
            __doc__ or "",
        )
        if not mlflow_installed():
            fail("tracking needs mlflow: pip install 'spap[tracking]' (make install has it)")
        uri = args["tracking.uri"] or default_uri()
        try:
            run_id = log_run_dir(Path(args["run"]), uri, args["tracking.experiment"] or None)
        except TrackingError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(EXIT_RUN_FAILED)
        print(f"logged {args['run']} as run {run_id} in {uri}")


if __name__ == "__main__":
    main()
