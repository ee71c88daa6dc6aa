"""Publish finished runs in the README (and outputs/published/), regenerated from their files.

    python -m pipelines.publish [table1=DIR] [figure_p1=DIR] [table2=DIR] [bench=DIR] [readme=README.md]
                                [published=outputs/published]
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.tools.publish import FILES, PUBLISHED_DIR, publish


def main() -> None:
    args = key_values(sys.argv[1:], {**{name: "" for name in FILES}, "readme": "README.md",
                                      "published": str(PUBLISHED_DIR)})
    runs = {name: Path(args[name]) for name in FILES if args[name]}
    if not runs:
        fail(f"nothing to publish: give one or more of {' '.join(f'{n}=DIR' for n in FILES)}")
    with user_errors():
        names = publish(runs, Path(args["readme"]), Path(args["published"]))
    print(f"published {', '.join(names)} in {args['readme']} and {args['published']}/")


if __name__ == "__main__":
    main()
