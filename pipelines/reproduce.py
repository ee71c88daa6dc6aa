"""Make every published run again and publish them: what `make reproduce-all` runs.

    python -m pipelines.reproduce [runs=table1,figure_p1,...] [resume=true] [extra="debug=smoke ..."]
                                  [folder=outputs/reproduce] [readme=README.md] [docs=docs]
                                  [published=outputs/published] [report=docs/reproduction.md]

runs: names from spap.config.experiments.PUBLISHED (default: all, in the report's order; the full
set takes about 3.5 hours on a 2-core machine). Before it starts it prints each run with an estimate:
the wall time its published run took, times this machine's IDM1 episode time over the published
bench's. extra: overrides added to every run's command. The publish that follows regenerates every
page that shows them (``docs``), the README's headline and docs/reproduction.md.
"""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.config.experiments import PUBLISHED
from spap.tools.publish import DOCS_DIR, PUBLISHED_DIR, REPORT
from spap.tools.reproduce import REPRODUCE_DIR, reproduce


def main() -> None:
    args = key_values(
        sys.argv[1:],
        {
            "runs": ",".join(PUBLISHED),
            "resume": "false",
            "extra": "",
            "folder": str(REPRODUCE_DIR),
            "readme": "README.md",
            "docs": str(DOCS_DIR),
            "published": str(PUBLISHED_DIR),
            "report": str(REPORT),
        },
        {
            "runs": "the published runs to make, comma-separated (spap.config.experiments.PUBLISHED)",
            "resume": "true: finish an interrupted reproduction (finished rows are kept)",
            "extra": 'overrides added to every run\'s command, e.g. "debug=smoke"',
            "folder": "where the runs are made, one folder each",
            "readme": "the README the publish rewrites",
            "docs": "the documentation pages the publish rewrites",
            "published": "where the publish copies the runs' files",
            "report": "docs/reproduction.md",
        },
        __doc__ or "",
    )
    if args["resume"] not in ("true", "false"):
        fail(f"resume={args['resume']!r} is not allowed: expected true or false")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    names = [n.strip() for n in args["runs"].strip("[]").split(",") if n.strip()]
    publish_args = [f"{key}={args[key]}" for key in ("readme", "docs", "published", "report")]
    with user_errors():
        done = reproduce(
            names,
            Path(args["folder"]),
            args["resume"] == "true",
            shlex.split(args["extra"]),
            publish_args,
            Path(args["published"]),
        )
    print(f"reproduced and published {', '.join(done)}")


if __name__ == "__main__":
    main()
