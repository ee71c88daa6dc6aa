"""Experiment runs under one of our readings, published beside the default ones (in the report, not the README)."""

from __future__ import annotations

RECOURSE_OVERRIDE = "planner.reward_model=recourse"
EXPERIMENTS = ("table1", "figure_p1", "table2")
# publish name -> (the experiment, the override its manifest must hold)
VARIANTS = {f"{name}_recourse": (name, RECOURSE_OVERRIDE) for name in EXPERIMENTS}


def experiment_of(name: str) -> str:
    """The experiment a published run ``name`` is (a variant's, or ``name`` itself)."""
    return VARIANTS[name][0] if name in VARIANTS else name
