"""Publish finished runs in the README (and outputs/published/), regenerated from their files.

    python -m pipelines.publish [table1=DIR] [figure_p1=DIR] [table2=DIR] [mechanism=DIR] [bench=DIR]
                                [table1_recourse=DIR] [figure_p1_recourse=DIR] [table2_recourse=DIR]
                                [readme=README.md] [published=outputs/published] [report=docs/reproduction.md]
                                [allow_failures=false]

A ``*_recourse`` run is its experiment run with ``planner.reward_model=recourse``; it goes into the report only.

Every publish also regenerates the reproduction report (``report``) from all published runs. A run in
which episodes failed (``on_failure=carry_on``) is refused unless ``allow_failures=true``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.tools.publish import PUBLISHABLE, PUBLISHED_DIR, REPORT, publish


def main() -> None:
    args = key_values(
        sys.argv[1:],
        {
            **dict.fromkeys(PUBLISHABLE, ""),
            "readme": "README.md",
            "published": str(PUBLISHED_DIR),
            "report": str(REPORT),
            "allow_failures": "false",
        },
    )
    runs = {name: Path(args[name]) for name in PUBLISHABLE if args[name]}
    if not runs:
        fail(f"nothing to publish: give one or more of {' '.join(f'{n}=DIR' for n in PUBLISHABLE)}")
    if args["allow_failures"] not in ("true", "false"):
        fail(f"allow_failures={args['allow_failures']!r} is not allowed: expected true or false")
    with user_errors():
        names = publish(
            runs,
            Path(args["readme"]),
            Path(args["published"]),
            Path(args["report"]),
            allow_failures=args["allow_failures"] == "true",
        )
    print(
        f"published {', '.join(names)} in {args['readme']} and {args['published']}/; report: {args['report']}"
    )


if __name__ == "__main__":
    main()
