"""Publish finished runs in the README (and outputs/published/), regenerated from their files.

    python -m pipelines.publish [table1=DIR] [figure_p1=DIR] [table2=DIR] [mechanism=DIR] [bench=DIR]
                                [readme=README.md] [published=outputs/published] [report=docs/reproduction.md]

Every publish also regenerates the reproduction report (``report``) from all published runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.tools.publish import FILES, PUBLISHED_DIR, REPORT, publish


def main() -> None:
    args = key_values(sys.argv[1:], {**{name: "" for name in FILES}, "readme": "README.md",
                                      "published": str(PUBLISHED_DIR), "report": str(REPORT)})
    runs = {name: Path(args[name]) for name in FILES if args[name]}
    if not runs:
        fail(f"nothing to publish: give one or more of {' '.join(f'{n}=DIR' for n in FILES)}")
    with user_errors():
        names = publish(runs, Path(args["readme"]), Path(args["published"]), Path(args["report"]))
    print(f"published {', '.join(names)} in {args['readme']} and {args['published']}/; report: {args['report']}")


if __name__ == "__main__":
    main()
