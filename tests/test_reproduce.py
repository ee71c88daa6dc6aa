"""make reproduce-all's plan: every published run with an estimate from its published wall time."""

from __future__ import annotations

import json
import re

from spap.config.experiments import PUBLISHED
from spap.tools.publish import wall_time_s
from spap.tools.reproduce import plan
from tests.conftest import ROOT

PUBLISHED_DIR = ROOT / "outputs" / "published"


def _minutes(line: str) -> int:
    found = re.search(r"about (\d+) min", line)
    assert found, line
    return int(found[1])


def test_the_plan_lists_every_run_with_its_published_wall_time() -> None:
    lines = plan(list(PUBLISHED), PUBLISHED_DIR)
    assert len(lines) == 1 + len(PUBLISHED)
    for line, name in zip(lines[1:], PUBLISHED):
        manifest = json.loads((PUBLISHED_DIR / name / "manifest.json").read_text())
        assert f"] {name} (" in line
        assert _minutes(line) == round(wall_time_s(manifest) / 60)
    total_h = (
        sum(
            wall_time_s(json.loads((PUBLISHED_DIR / n / "manifest.json").read_text()))
            for n in PUBLISHED
        )
        / 3600
    )
    assert f"about {total_h:.1f} h in all" in lines[0]


def test_the_plan_scales_by_this_machines_speed() -> None:
    plain, doubled = plan(["table1"], PUBLISHED_DIR), plan(["table1"], PUBLISHED_DIR, factor=2.0)
    assert abs(_minutes(doubled[1]) - 2 * _minutes(plain[1])) <= 1
    assert "times 2.00 for this machine" in doubled[0]


def test_a_run_not_published_has_no_estimate(tmp_path) -> None:  # type: ignore[no-untyped-def]
    lines = plan(["table2"], tmp_path)
    assert "no published run to estimate from" in lines[1]
    assert lines[0] == f"reproduce: 1 runs, no estimate (no published run in {tmp_path}):"


def test_the_plan_says_its_estimate_is_of_the_published_scale() -> None:
    header = plan(["table1"], PUBLISHED_DIR, extra=["debug=smoke"])[0]
    assert header.endswith("; at the published scale, which debug=smoke may change):")
