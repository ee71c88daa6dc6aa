"""Experiment runs under one of our readings, published beside the default ones (in the report, and in the README
where it has a section for them)."""

from __future__ import annotations

RECOURSE_OVERRIDE = "planner.reward_model=recourse"
UNCERTAIN_SPEED_OVERRIDE = "scenario=uncertain_speed"
EXPERIMENTS = ("table1", "figure_p1", "table2")
# [s] the reward horizons Table II is published at under uncertain_speed
UNCERTAIN_SPEED_HORIZONS_S = (1, 3, 8)
RECOURSE = {name: f"{name}_recourse" for name in EXPERIMENTS}  # each experiment's recourse run
UNCERTAIN_SPEED_TABLE2 = {h: f"table2_uncertain_speed_{h}s" for h in UNCERTAIN_SPEED_HORIZONS_S}
# publish name -> (the experiment, the overrides its manifest must hold, space-separated)
VARIANTS = {variant: (name, RECOURSE_OVERRIDE) for name, variant in RECOURSE.items()}
VARIANTS["table1_uncertain_speed"] = ("table1", UNCERTAIN_SPEED_OVERRIDE)
VARIANTS.update(
    {
        variant: ("table2", f"{UNCERTAIN_SPEED_OVERRIDE} planner.reward_horizon_s={h}")
        for h, variant in UNCERTAIN_SPEED_TABLE2.items()
    }
)


def experiment_of(name: str) -> str:
    """The experiment a published run ``name`` is (a variant's, or ``name`` itself)."""
    return VARIANTS[name][0] if name in VARIANTS else name
