"""The finished runs under outputs/, and two runs side by side.

    python -m pipelines.runs [root=outputs] [rows=false]   list: pipeline, date, commit, overrides, headline
    python -m pipelines.runs compare A B                   main tables side by side, and the config keys that differ
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from spap.cli import fail, key_values, user_errors
from spap.tools.runs import compare, list_runs


def _print(frame: pd.DataFrame, width: int = 60) -> None:
    """The whole frame, each text cell cut to ``width`` characters (a run's full record is its manifest.json)."""
    cut = frame.apply(lambda col: col.map(lambda v: v if not isinstance(v, str) or len(v) <= width
                                          else v[:width - 3] + "...")) if not frame.empty else frame
    with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 250):
        print(cut.to_string(index=False))


def main() -> None:
    argv = sys.argv[1:]
    with user_errors():
        if argv[:1] == ["compare"]:
            if len(argv) != 3:
                fail(f"compare {' '.join(argv[1:])!r} is not allowed: expected compare RUN_A RUN_B")
            table, differences = compare(Path(argv[1]), Path(argv[2]))
            print(f"A = {argv[1]}\nB = {argv[2]}\n")
            _print(table.round(4))
            print("\nconfig keys that differ:" if not differences.empty else "\nthe configs are the same")
            if not differences.empty:
                _print(differences)
            return
        args = key_values(argv, {"root": "outputs", "rows": "false"})
        if args["rows"] not in ("true", "false"):
            fail(f"rows={args['rows']!r} is not allowed: expected true or false")
        runs = list_runs(Path(args["root"]), include_rows=args["rows"] == "true")
        if runs.empty:
            print(f"no finished runs under {args['root']}")
            return
        _print(runs)


if __name__ == "__main__":
    main()
