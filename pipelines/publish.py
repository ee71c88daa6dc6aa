"""Publish finished runs: their files into outputs/published/, their results into the documentation pages.

    python -m pipelines.publish [table1=DIR] [figure_p1=DIR] [table2=DIR] [mechanism=DIR] [bench=DIR] ...
                                [again=false] [readme=README.md] [docs=docs] [published=outputs/published]
                                [report=docs/reproduction.md] [allow_failures=false]

NAME=DIR for every published run (``spap.config.experiments.PUBLISHED``); a variant (``*_recourse``,
``*_uncertain_speed*``) goes into the report only. ``again=true`` publishes every run already in
``published`` from its own copy: every page's results regenerate without a new run.

Each run's section is rewritten in whichever page of ``docs`` holds its markers (and Table I's headline
in the README); every publish regenerates the reproduction report (``report``) and prints the files it
changed. A run in which episodes failed (``on_failure=carry_on``) is refused unless ``allow_failures=true``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import fail, key_values, user_errors
from spap.config.experiments import PUBLISHED
from spap.tools.publish import DOCS_DIR, PUBLISHABLE, PUBLISHED_DIR, REPORT, publish

FLAGS = ("again", "allow_failures")  # true | false


def main() -> None:
    args = key_values(
        sys.argv[1:],
        {
            **dict.fromkeys(PUBLISHABLE, ""),
            "again": "false",
            "readme": "README.md",
            "docs": str(DOCS_DIR),
            "published": str(PUBLISHED_DIR),
            "report": str(REPORT),
            "allow_failures": "false",
        },
        {
            **{name: f"a finished run: {run.title}" for name, run in PUBLISHED.items()},
            "again": "true: publish every run already in `published` from its own copy",
            "readme": "the README (its headline and commands)",
            "docs": "the documentation pages holding the results sections",
            "published": "where the runs' files are copied",
            "report": "docs/reproduction.md, regenerated from everything published",
            "allow_failures": "true: publish a run in which episodes failed (its claims say not checked)",
        },
        __doc__ or "",
    )
    for flag in FLAGS:
        if args[flag] not in ("true", "false"):
            fail(f"{flag}={args[flag]!r} is not allowed: expected true or false")
    published = Path(args["published"])
    runs = {name: Path(args[name]) for name in PUBLISHABLE if args[name]}
    if args["again"] == "true":
        again = {
            n: published / n for n in PUBLISHABLE if (published / n / "manifest.json").is_file()
        }
        runs = {**again, **runs}
    if not runs:
        fail(
            f"nothing to publish: give one or more of {' '.join(f'{n}=DIR' for n in PUBLISHABLE)}, "
            f"or again=true (nothing is published in {published}/ yet)"
        )
    with user_errors():
        written = publish(
            runs,
            Path(args["readme"]),
            published,
            Path(args["report"]),
            allow_failures=args["allow_failures"] == "true",
            docs_dir=Path(args["docs"]),
        )
    print(f"published {', '.join(runs)} in {published}/")
    print("changed: " + (", ".join(written) if written else "nothing (every page was up to date)"))


if __name__ == "__main__":
    main()
