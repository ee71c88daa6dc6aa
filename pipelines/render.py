"""Rebuild a finished experiment's tables, figure and claims from its episodes.parquet, without simulating.

python -m pipelines.render run=DIR      (DIR from pipelines.table1, figure_p1 or table2)
"""

from __future__ import annotations

import sys
from pathlib import Path

from spap.cli import key_values, user_errors
from spap.experiments.pipeline import render


def main() -> None:
    args = key_values(
        sys.argv[1:],
        {"run": None},
        {"run": "a finished table1, figure_p1, table2, mechanism or uncertain_speed run folder"},
        __doc__ or "",
    )
    with user_errors():
        print(render(Path(args["run"])))


if __name__ == "__main__":
    main()
