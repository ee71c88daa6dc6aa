"""The parameters page is generated from conf/ and must match it."""

from __future__ import annotations

from spap.tools.docs_table import parameter_rows, render, with_readme_section
from tests.conftest import ROOT


def test_parameters_page_is_up_to_date() -> None:
    assert (ROOT / "docs" / "parameters.md").read_text() == render(), \
        "run: python -m spap.tools.docs_table"


def test_readme_lists_our_parameter_choices_as_generated() -> None:
    text = (ROOT / "README.md").read_text()
    assert with_readme_section(text) == text, "run: python -m spap.tools.docs_table"
    assert "`planner.reward_horizon_s`" in text


def test_every_listed_parameter_has_a_unit_a_source_and_a_reason() -> None:
    rows = parameter_rows()
    assert len(rows) > 30
    for row in rows:
        assert row["unit"], row
        if row["source"] == "ours":
            assert len(row["reason"]) > 5, row
