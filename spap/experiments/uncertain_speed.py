"""Issue 21's measurements under ``scenario=uncertain_speed`` (ours; the paper has no such experiment).

Paired variants on the same episodes, built on the mechanism experiment's machinery (``mechanism.rows`` and
``mechanism.render``: variants, reward horizons, comparisons): SPAP at N_s = 10 and 50 for boxes of S's
parameters of growing width (does the number of samples matter more as S's speed gets more uncertain?), SPAP
with the true against uniform route probabilities (does the expectation matter at all, Sec. III-A), and SPAP
against MPC and MPC+agg. Writes uncertain_speed.csv, uncertain_speed_paired.csv, uncertain_speed.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from spap.experiments import mechanism
from spap.experiments.claims import Claim

TITLE = "Uncertain S speed"
CLAIMS_TITLE = (
    "Uncertain S speed: what each comparison measured on this run (our checks: the paper has no such "
    "experiment)"
)
rows = mechanism.rows


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any]
) -> tuple[str, list[Claim]]:
    """Write uncertain_speed.csv, uncertain_speed_paired.csv and uncertain_speed.md; the markdown and claims."""
    return mechanism.render(run_dir, episodes, config, name="uncertain_speed")
