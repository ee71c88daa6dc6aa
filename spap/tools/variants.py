"""Experiment runs under one of our readings, published beside the default ones (in the report, not the README)."""

from __future__ import annotations

RECOURSE_OVERRIDE = "planner.reward_model=recourse"
UNCERTAIN_SPEED_OVERRIDE = "scenario=uncertain_speed"
EXPERIMENTS = ("table1", "figure_p1", "table2")
# publish name -> (the experiment, the overrides its manifest must hold, space-separated)
VARIANTS = {f"{name}_recourse": (name, RECOURSE_OVERRIDE) for name in EXPERIMENTS}
VARIANTS["table1_uncertain_speed"] = ("table1", UNCERTAIN_SPEED_OVERRIDE)
VARIANTS.update({f"table2_uncertain_speed_{h}s": ("table2", f"{UNCERTAIN_SPEED_OVERRIDE} planner.reward_horizon_s={h}")
                 for h in (1, 3, 8)})


def experiment_of(name: str) -> str:
    """The experiment a published run ``name`` is (a variant's, or ``name`` itself)."""
    return VARIANTS[name][0] if name in VARIANTS else name
