"""The parameters page is generated from conf/ and must match it."""

from __future__ import annotations

from spap.tools.docs_table import parameter_rows, render, with_readme_section
from tests.conftest import ROOT, compose_config


def test_parameters_page_is_up_to_date() -> None:
    assert (ROOT / "docs" / "parameters.md").read_text() == render(), (
        "run: python -m spap.tools.docs_table"
    )


def test_readme_lists_our_parameter_choices_as_generated() -> None:
    text = (ROOT / "README.md").read_text()
    assert with_readme_section(text) == text, "run: python -m spap.tools.docs_table"
    assert "`planner.reward_horizon_s`" in text


def test_every_listed_parameter_has_a_unit_a_source_and_a_reason() -> None:
    rows = parameter_rows()
    listed = {row["key"] for row in rows}
    # every scenario key a run composes is on the page (route_probs: null = sampled, no unit to give)
    composed = {f"scenario.{key}" for key in compose_config("sweep").scenario} - {
        "scenario.route_probs"
    }
    assert composed <= listed, sorted(composed - listed)
    assert {"planner.n_samples", "planner.horizon_s", "backend.chunk_episodes"} <= listed
    for row in rows:
        assert row["unit"], row
        if row["source"] == "ours":
            assert len(row["reason"]) > 5, row
