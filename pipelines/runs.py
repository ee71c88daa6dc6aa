"""The runs in the MLflow tracking store, and N runs compared on their shared episodes.

python -m pipelines.runs [pipeline=table1] [filter="metrics.safety_rate < 1"] [children=false] [top=50]
                         [tracking.uri=...]
    newest first: run id, name, pipeline, status, start, commit, overrides, headline numbers, run directory
python -m pipelines.runs compare RUN RUN [RUN ...] [tracking.uri=...]
    RUN: a run directory or a run id; the runs' tables side by side, each run's paired difference
    against the first (same seed: the same episodes) with its 95 % interval, the config keys that differ
"""

from __future__ import annotations

import sys

import pandas as pd

from spap.cli import EXIT_RUN_FAILED, fail, key_values, user_errors
from spap.tracking.query import TrackingError, compare, list_runs, resolve_run
from spap.tracking.warm import default_uri, mlflow_installed


def _print(frame: pd.DataFrame, width: int = 60) -> None:
    """The whole frame, each text cell cut to ``width`` characters (a run's full record is its manifest.json)."""
    cut = (
        frame.apply(
            lambda col: col.map(
                lambda v: v if not isinstance(v, str) or len(v) <= width else v[: width - 3] + "..."
            )
        )
        if not frame.empty
        else frame
    )
    with pd.option_context(
        "display.max_rows", None, "display.max_columns", None, "display.width", 250
    ):
        print(cut.to_string(index=False))


def _compare(argv: list[str]) -> None:
    refs = [a for a in argv if not a.startswith("tracking.uri=")]
    uri = (
        next((a.split("=", 1)[1] for a in argv if a.startswith("tracking.uri=")), "")
        or default_uri()
    )
    if len(refs) < 2:
        fail(
            f"compare {' '.join(refs)!r} is not allowed: expected compare RUN RUN [RUN ...] (run directories or "
            "run ids)"
        )
    runs, results, differing = compare([resolve_run(ref, uri) for ref in refs])
    _print(runs)
    print()
    _print(results.round(4))
    print("\nconfig keys that differ:" if not differing.empty else "\nthe configs are the same")
    if not differing.empty:
        _print(differing)


def main() -> None:
    argv = sys.argv[1:]
    with user_errors():
        try:
            if argv[:1] == ["compare"]:
                _compare(argv[1:])
                return
            args = key_values(
                argv,
                {
                    "pipeline": "",
                    "filter": "",
                    "children": "false",
                    "top": "50",
                    "tracking.uri": "",
                },
                {
                    "pipeline": "only this pipeline's runs (table1, sweep, ...)",
                    "filter": "an MLflow search filter, e.g. metrics.safety_rate < 1",
                    "children": "true: experiments' rows and multiruns' jobs too",
                    "top": "at most this many runs, newest first",
                    "tracking.uri": "the store (default: outputs/mlflow.db)",
                },
                __doc__ or "",
            )
            if args["children"] not in ("true", "false"):
                fail(f"children={args['children']!r} is not allowed: expected true or false")
            if not args["top"].isdigit() or int(args["top"]) < 1:
                fail(f"top={args['top']!r} is not allowed: expected a positive integer")
            if not mlflow_installed():
                fail(
                    "listing runs needs mlflow: pip install 'spap[tracking]' (make install has it)"
                )
            uri = args["tracking.uri"] or default_uri()
            runs = list_runs(
                uri,
                args["pipeline"] or None,
                args["filter"],
                args["children"] == "true",
                int(args["top"]),
            )
        except TrackingError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(EXIT_RUN_FAILED)
        if runs.empty:
            print(
                f"no runs in {uri}{' matching the filter' if args['filter'] or args['pipeline'] else ''} "
                "(python -m pipelines.track run=DIR logs a finished run)"
            )
            return
        _print(runs)


if __name__ == "__main__":
    main()
