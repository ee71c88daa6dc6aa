"""Episodes of a run worth watching, each with its replay command (spap.experiments.episodes).

python -m pipelines.episodes run=DIR [compare=[spap,mpc_agg]] [metric=average_speed] [top=5]
                             [where="route == 2 and q_a > 0.5"] [unsafe=false] [out=FILE.csv]

Without compare: the run's two planners, or (more than two, as Table I) SPAP and the fastest other.
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.experiments.episodes import Query, default_planners, find, format_found
from spap.sweep.outputs import atomic_write_text

BOOLEANS = {"true": True, "false": False}


def main() -> None:
    args = key_values(
        sys.argv[1:],
        {
            "run": None,
            "compare": "",
            "metric": "average_speed",
            "top": "5",
            "where": "",
            "unsafe": "false",
            "out": "",
        },
        {
            "run": "a finished run folder (a sweep, or an experiment with rows/)",
            "compare": "one or two planners (config or table names); default: see above",
            "metric": "a numeric episode column to rank the paired differences by",
            "top": "episodes per direction",
            "where": "a pandas query over the episode's columns (route, q_a, lc1_m, ...)",
            "unsafe": "true: only episodes where one of the planners was unsafe",
            "out": "the CSV written (default: RUN/episodes_found.csv)",
        },
        __doc__ or "",
    )
    run = Path(args["run"])
    if not run.is_dir():
        fail(f"run={args['run']!r} is not allowed: expected an existing run directory")
    planners = [p.strip() for p in args["compare"].strip("[]").split(",") if p.strip()]
    if not args["compare"]:
        with user_errors():
            planners = default_planners(run)
        print(f"comparing {' and '.join(planners)} (compare=[A,B] to choose)", file=sys.stderr)
    if not 1 <= len(planners) <= 2:
        fail(
            f"compare={args['compare']!r} is not allowed: expected one planner or two, e.g. compare=[spap,mpc_agg]"
        )
    if not args["top"].isdigit() or int(args["top"]) < 1:
        fail(f"top={args['top']!r} is not allowed: expected a positive number of episodes")
    if args["unsafe"] not in BOOLEANS:
        fail(f"unsafe={args['unsafe']!r} is not allowed: expected true or false")
    query = Query(
        run=run,
        planners=planners,
        metric=args["metric"],
        top=int(args["top"]),
        where=args["where"],
        unsafe=BOOLEANS[args["unsafe"]],
    )
    with user_errors():
        found = find(query)
    out = Path(args["out"]) if args["out"] else run / "episodes_found.csv"
    atomic_write_text(out, found.to_csv(index=False))
    print(format_found(found, query.metric))
    print(f"\n{len(found)} episode(s); written to {out}")


if __name__ == "__main__":
    main()
