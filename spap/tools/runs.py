"""Experiment tracking: list the finished runs under a folder, compare two runs' tables and configs.

Every finished run directory holds a manifest.json (pipeline, config, overrides,
commit, machine, wall time); that is all this needs. Rows of an experiment
(``rows/...``) are sweeps of their own and are listed only with ``rows=true``;
``published/`` holds copies of runs and is not listed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from spap.config.diff import differences
from spap.errors import UserError

MAIN_TABLE = {"sweep": "summary.csv", "table1": "table1.csv", "figure_p1": "figure_p1.csv", "table2": "table2.csv"}
TABLE_KEYS = {"sweep": ["planner"], "table1": ["planner"], "figure_p1": ["planner", "p1"],
              "table2": ["planner", "n_samples"]}
METRICS = ["safety_rate", "average_speed", "final_speed"]


def _manifest(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "manifest.json"
    if not path.is_file():
        raise UserError(f"run={str(run_dir)!r} is not allowed: expected a finished run directory with manifest.json")
    return json.loads(path.read_text())


def _headline(run_dir: Path, pipeline: str) -> str:
    """A few numbers that identify a run's result."""
    if pipeline == "bench" and (run_dir / "bench.json").is_file():
        bench = json.loads((run_dir / "bench.json").read_text())
        times = [f"{name} {p['decision_ms_median']:.3f} ms" for name, p in bench["planners"].items()
                 if name in ("SPAP", "MPC")]
        return "; ".join([*times, f"speed-up {bench['speedup']['ratio']:.2f}x"])
    table_path = run_dir / MAIN_TABLE.get(pipeline, "")
    if not table_path.is_file():
        return ""
    table = pd.read_csv(table_path)
    if pipeline in ("sweep", "table1"):
        return "; ".join(f"{r.planner} {100 * r.safety_rate:.1f}% {r.average_speed:.2f} m/s" for r in table.itertuples())
    if pipeline == "table2":
        return "; ".join(f"N_s={r.n_samples} {r.average_speed:.2f} m/s {1e3 * r.time_cost_s:.2f} ms" for r in table.itertuples())
    claims = run_dir / "claims.md"
    held = claims.read_text().strip().splitlines()[-1] if claims.is_file() else ""
    return f"{table['planner'].nunique()} planners x {table['p1'].nunique()} p1 values; {held}"


def list_runs(root: Path, include_rows: bool = False) -> pd.DataFrame:
    """One row per finished run under ``root``, newest first."""
    root = Path(root)
    if not root.is_dir():
        raise UserError(f"root={str(root)!r} is not allowed: expected a folder that holds run directories")
    records = []
    for path in root.rglob("manifest.json"):
        run_dir = path.parent
        parts = run_dir.relative_to(root).parts
        if (not include_rows and "rows" in parts) or "published" in parts:  # published/: copies of listed runs
            continue
        manifest = json.loads(path.read_text())
        pipeline = manifest.get("pipeline", "?")
        commit = (manifest.get("git") or {}).get("commit") or ""
        records.append({"run": str(run_dir), "pipeline": pipeline, "finished_utc": manifest.get("finished_utc", ""),
                        "commit": commit[:10] + ("+dirty" if (manifest.get("git") or {}).get("dirty") else ""),
                        "wall_time_s": manifest.get("wall_time_s"), "overrides": " ".join(manifest.get("overrides", [])),
                        "headline": _headline(run_dir, pipeline)})
    frame = pd.DataFrame(records, columns=["run", "pipeline", "finished_utc", "commit", "wall_time_s", "overrides",
                                           "headline"])
    return frame.sort_values("finished_utc", ascending=False, kind="stable").reset_index(drop=True)


def config_differences(a: dict[str, Any], b: dict[str, Any]) -> pd.DataFrame:
    """key, value in A, value in B for every config key that differs (missing on one side: <absent>)."""
    return pd.DataFrame(differences(a, b), columns=["key", "a", "b"])


def compare(run_a: Path, run_b: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(the two runs' main tables side by side with B - A, the config keys that differ)."""
    run_a, run_b = Path(run_a), Path(run_b)
    ma, mb = _manifest(run_a), _manifest(run_b)
    if ma["pipeline"] != mb["pipeline"]:
        raise UserError(f"compare {run_b} is not allowed: it is a {mb['pipeline']!r} run and {run_a} a "
                        f"{ma['pipeline']!r} run; compare runs of the same pipeline")
    pipeline = ma["pipeline"]
    name, keys = MAIN_TABLE[pipeline], TABLE_KEYS[pipeline]
    tables = []
    for run_dir in (run_a, run_b):
        if not (run_dir / name).is_file():
            raise UserError(f"run={str(run_dir)!r} is not allowed: it has no {name}")
        tables.append(pd.read_csv(run_dir / name)[keys + METRICS])
    both = tables[0].merge(tables[1], on=keys, how="outer", suffixes=("_a", "_b"))
    for metric in METRICS:
        both[f"{metric}_b_minus_a"] = both[f"{metric}_b"] - both[f"{metric}_a"]
    return both, config_differences(ma["config"], mb["config"])
