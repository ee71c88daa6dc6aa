"""Every option of every config group composes and validates against its schema."""

from __future__ import annotations

import pytest

from spap.cli import group_options
from spap.config.schema import ConfigError, ScenarioConfig
from spap.planners.base import build_planner
from tests.conftest import typed

GROUPS = ["scenario", "planner", "prediction", "aggressiveness", "backend"]


@pytest.mark.parametrize("group, option", [(g, o) for g in GROUPS for o in group_options(g)])
def test_every_group_option_composes(group: str, option: str) -> None:
    config = typed(overrides=[f"{group}={option}"])
    node = getattr(config, group)
    assert getattr(node, "name", option) == option or group == "scenario"
    if group == "planner":
        assert build_planner(node, config.scenario).display_name == node.display_name


def test_planner_display_names_are_the_paper_names() -> None:
    names = {o: typed(overrides=[f"planner={o}"]).planner.display_name for o in group_options("planner")}
    assert {k: v for k, v in names.items() if k.startswith("idm")} == {"idm1": "IDM1", "idm2": "IDM2", "idm3": "IDM3"}


def test_idm_desired_speed_follows_the_scenario() -> None:
    assert typed(overrides=["planner=idm2", "scenario.desired_speed=22"]).planner.desired_speed_mps == 22.0


@pytest.mark.parametrize("field, value, key", [
    ("s_gap0_m", [40.0, 10.0], "scenario.s_gap0_m"),
    ("lc_aggr_coeff_m", 5.0, "scenario.lc_aggr_coeff_m"),
    ("min_gap_m", 3.0, "scenario.min_gap_m"),
    ("s_gap0_m", [15.0, 400.0], "scenario.s_gap0_m"),  # route 3 could not reach lane 2 before the ramp
])
def test_scenario_cross_checks_name_the_key(field: str, value: object, key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        ScenarioConfig(**{field: value})
