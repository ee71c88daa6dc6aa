"""The command line of the experiment pipelines (``python -m pipelines.table1`` and the others)."""

from __future__ import annotations

from functools import partial

from spap.cli import hydra_command
from spap.experiments.pipeline import run, validator


def planner_key(arg: str) -> str:
    """``planner.KEY=V`` sets a key of the rows' planners; the experiment's ``planner`` node starts empty,
    so Hydra needs it as ``++planner.KEY=V``."""
    return f"++{arg}" if arg.startswith("planner.") else arg


def main(name: str) -> None:
    """Check the command line, then run experiment ``name`` under Hydra."""
    hydra_command(f"experiment/{name}", validator(name), partial(run, name), rewrite=planner_key)
