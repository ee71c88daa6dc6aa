"""Every option of every config group composes and validates against its schema."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from spap.config.paths import CONF_DIR, group_options
from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError
from spap.experiments.paper import paper_table1
from spap.planners.base import build_planner, planner_class
from tests.conftest import compose_config, typed

GROUPS = ["scenario", "planner", "prediction", "aggressiveness", "stress", "backend"]


@pytest.mark.parametrize("group, option", [(g, o) for g in GROUPS for o in group_options(g)])
def test_every_group_option_composes_with_its_own_values(group: str, option: str) -> None:
    """Selecting ``group=option`` gives the values that option's file sets (its interpolations resolved)."""
    composed = compose_config(overrides=[f"{group}={option}"])
    own = OmegaConf.load(CONF_DIR / group / f"{option}.yaml")
    for key in (k for k in own if k != "defaults" and not OmegaConf.is_interpolation(own, k)):
        assert composed[group][key] == own[key], f"{group}/{option}.yaml sets {key}={own[key]!r}"
    node = getattr(OmegaConf.to_object(composed), group)
    if group == "planner":
        planner = build_planner(node, typed().scenario)
        assert type(planner) is planner_class(node._target_) and planner.config is node


def test_planner_display_names_are_the_paper_names() -> None:
    names = {
        typed(overrides=[f"planner={o}"]).planner.display_name for o in group_options("planner")
    }
    ours = {"Greedy", "Greedy+agg"}  # the worst-case greedy ablation (not in the paper)
    assert names - ours == set(paper_table1()["planner"]) and ours <= names


def test_idm_desired_speed_follows_the_scenario() -> None:
    assert (
        typed(overrides=["planner=idm2", "scenario.desired_speed=22"]).planner.desired_speed_mps
        == 22.0
    )


@pytest.mark.parametrize(
    "field, value, key",
    [
        ("s_gap0_m", [40.0, 10.0], "scenario.s_gap0_m"),
        ("lc_aggr_coeff_m", 5.0, "scenario.lc_aggr_coeff_m"),
        ("min_gap_m", 3.0, "scenario.min_gap_m"),
        # route 3 could not reach lane 2 before the ramp
        ("s_gap0_m", [15.0, 400.0], "scenario.s_gap0_m"),
    ],
)
def test_scenario_cross_checks_name_the_key(field: str, value: object, key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        ScenarioConfig(**{field: value})


def test_the_smoke_config_shrinks_a_sweep_and_an_experiment() -> None:
    sweep = typed(overrides=["debug=smoke"])
    table1 = OmegaConf.to_object(compose_config("experiment/table1", ["debug=smoke"]))
    for config in (sweep, table1):
        assert (config.episodes, config.progress, config.record) == (8, False, "none")
    # a later override still wins
    assert typed(overrides=["debug=smoke", "episodes=3"]).episodes == 3


def test_a_planner_config_without_its_safety_threshold_names_the_key() -> None:
    """delta_d_s has no default in code: the planner files give ${scenario.min_gap_m} (d_m, one place)."""
    from spap.config.planners import SpapPlannerConfig

    with pytest.raises(ConfigError, match=r"planner\.safety_threshold_m='\?\?\?' is not allowed"):
        SpapPlannerConfig(
            _target_="spap.planners.spap.SpapPlanner", name="spap", display_name="SPAP"
        )
    for name in ("spap", "spap_agg", "mpc", "mpc_agg", "greedy", "greedy_agg"):
        cfg = compose_config("sweep", [f"planner={name}", "scenario.min_gap_m=12.5"])
        assert cfg.planner.safety_threshold_m == 12.5, name


def test_the_report_reads_only_comparisons_the_mechanism_run_makes() -> None:
    """Every comparison docs/reproduction.md reads is one of the mechanism experiment's (renaming a
    variant fails here, not as a silent "not measured" in the report)."""
    from spap.config.pipelines import reading_pairs
    from spap.tools.reproduction import MECHANISM_CONFIG, Readings

    config = OmegaConf.load(MECHANISM_CONFIG)
    compared = {tuple(pair) for pair in config.comparisons}
    readings = Readings.load()
    assert set(readings.roles) == set(config.readings)
    for role, pairs in readings.roles.items():
        assert pairs, role
        for a, b, label in pairs:
            assert (a, b) in compared, (role, a, b)
            assert label
    # a label defaults to the variants' labels, A - B
    spap, uniform = readings.pair("probabilities")
    assert readings.roles["probabilities"][0][2] == (
        f"{config.variants[spap].label} - {config.variants[uniform].label}"
    )
    assert reading_pairs(["a", "b"]) == [("a", "b", None)]
    assert reading_pairs([["a", "b", "l"], ["c", "d"]]) == [("a", "b", "l"), ("c", "d", None)]
    assert reading_pairs("a") == reading_pairs([["a"]]) == reading_pairs([]) == []
