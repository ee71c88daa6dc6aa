"""Full-scale checks, too long for the default run: `make test-slow` (or pytest -m slow)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import run_process

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


@pytest.mark.parametrize("scenario", ["default", "uncertain_speed"])
def test_safe_planners_have_no_unsafe_episode_in_2000_per_row(
    tmp_path: Path, scenario: str
) -> None:
    """Table I's exact-100% rows at 2,000 episodes each (SPAP's is Theorem 3.1; the others are ours to keep), in
    the default scenario and with S's speed uncertain."""
    out = tmp_path / "run"
    result = run_process(
        "pipelines.table1",
        "episodes=2000",
        "planners=[idm3,mpc,mpc_agg,spap,spap_agg]",
        f"scenario={scenario}",
        "progress=false",
        "record=unsafe",
        f"hydra.run.dir={out}",
        timeout=3600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    table = pd.read_csv(out / "table1.csv").set_index("planner")
    assert (table["safety_rate"] == 1.0).all(), table["safety_rate"]
    assert (table["episodes"] == 2000).all()
    # record=unsafe found nothing to record
    assert not list((out / "rows").glob("*/recordings/*.rrd"))


def test_the_driver_memory_is_flat_from_10000_to_100000_episodes(tmp_path: Path) -> None:
    """Issue #19's scale check: peak RSS of the driver and of the workers, each sweep in a fresh process."""
    from spap.tools.bench import TARGETS
    from spap.tools.memory import measure

    small, large = (measure(n, tmp_path / str(n), ["planner=idm1"]) for n in (10_000, 100_000))
    assert large["episodes"] == 100_000 and (tmp_path / "100000" / "episodes.parquet").is_file()
    assert (
        large["driver_peak_mib"] / small["driver_peak_mib"]
        <= TARGETS["memory_largest_over_smallest"]
    )
    assert (
        large["worker_peak_mib"] / small["worker_peak_mib"]
        <= TARGETS["memory_largest_over_smallest"]
    )
    rows = pd.read_parquet(tmp_path / "100000" / "episodes.parquet", columns=["episode"])["episode"]
    assert rows.tolist() == list(range(100_000))
