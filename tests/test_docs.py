"""The parameters page is generated from conf/ and must match it."""

from __future__ import annotations

from spap.docs_table import parameter_rows, render
from tests.conftest import ROOT


def test_parameters_page_is_up_to_date() -> None:
    assert (ROOT / "docs" / "parameters.md").read_text() == render(), \
        "run: python -m spap.docs_table > docs/parameters.md"


def test_every_listed_parameter_has_a_unit_a_source_and_a_reason() -> None:
    rows = parameter_rows()
    assert len(rows) > 30
    for row in rows:
        assert row["unit"], row
        if row["source"] == "ours":
            assert len(row["reason"]) > 5, row
