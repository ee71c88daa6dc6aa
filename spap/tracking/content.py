"""What a finished run directory says, as tracking data: params, metrics, tags, files, child runs.

MLflow-free: the run directory is the truth, and this module is the one reading of it that every
tracking path (the live run, ``pipelines.track``, a multirun's parent) logs. Metric names follow
MLflow's rules (letters, digits, ``_ - . /`` and spaces): a sweep's are its summary's columns
(``safety_rate``, ``average_speed_ci_low``, ...); an experiment's carry their row as a prefix
(``spap_agg/average_speed``, ``spap/p1_0.4/safety_rate``, ``spap/n_samples_50/time_cost_s``).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from spap.config.diff import flatten
from spap.config.experiments import EXPERIMENTS

# pipeline -> (its main table, the columns naming a row)
MAIN_TABLES: dict[str, tuple[str, list[str]]] = {
    "sweep": ("summary.csv", ["planner"]),
    **{name: (e.main_table, list(e.row_columns)) for name, e in EXPERIMENTS.items()},
}
PAIRED_TABLES: dict[
    str, tuple[str, list[str], str]
] = {  # pipeline -> (file, row columns, metric prefix)
    "table1": ("paired_vs_spap.csv", ["planner"], "vs_spap"),
}
NUMERIC_JSON = {
    "bench": "bench.json",
    "replay": "episode.json",
}  # pipelines whose metrics are a JSON's numbers
ARTIFACT_SUFFIXES = (".csv", ".md", ".png", ".json", ".parquet", ".rrd", ".log", ".yaml")
NOT_ARTIFACTS = ("tracking.json",)  # the tracking's own bookkeeping
TRACKING_FILE = "tracking.json"
CLAIMS_FILE = "claims.json"
MAX_PARAM_CHARS = 6000  # MLflow's limit on a param's value
CLAIM_HOLDS, CLAIM_FAILS = "holds", "does not hold"


@dataclass
class RunContent:
    """One run as the tracking store will hold it."""

    run_dir: Path
    pipeline: str
    name: str  # the run's name in the UI
    params: dict[str, str] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)
    # copied as artifacts (paths relative to run_dir kept)
    files: list[Path] = field(default_factory=list)
    # too many or too large: logged as a list of paths
    listed: list[Path] = field(default_factory=list)
    children: list[RunContent] = field(default_factory=list)  # an experiment's rows


@dataclass(frozen=True)
class ArtifactLimits:
    """When files are logged by path instead of copied (tracking.recordings_copied_max, file_copied_max_mb)."""

    recordings_copied_max: int = 20
    file_copied_max_mb: float = 100.0


def slug(text: str) -> str:
    """``text`` as a metric or tag name part: lower case, ``+ < > %`` spelled out, other symbols ``_``."""
    text = (
        str(text)
        .lower()
        .replace("+", "_")
        .replace(">", " gt ")
        .replace("<", " lt ")
        .replace("%", " pct ")
    )
    text = re.sub(r"[^a-z0-9_.\-]+", "_", text)
    return re.sub(r"_+", "_", text).strip("_.")  # "." and ".." are not names MLflow takes


def _key_part(column: str, value: Any) -> str:
    if column in ("planner", "variant"):
        return slug(value)
    if isinstance(value, float):
        value = f"{value:g}"
    return f"{slug(column)}_{value}"


def params_of(config: dict[str, Any]) -> dict[str, str]:
    """A resolved config as MLflow params: ``{"planner.n_samples": "50", ...}`` (lists as JSON, Hydra's node left
    out, values cut to MLflow's limit)."""

    def text(value: Any) -> str:
        shown = (
            json.dumps(value)
            if isinstance(value, (list, tuple))
            else "null"
            if value is None
            else str(value)
        )
        return shown[:MAX_PARAM_CHARS]

    return {
        key: text(value)
        for key, value in flatten({k: v for k, v in config.items() if k != "hydra"}).items()
    }


def _number(value: Any) -> float | None:
    """A finite float for a metric, or None (text, NaN, missing)."""
    if isinstance(value, bool):
        return float(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def table_metrics(
    table: pd.DataFrame, keys: list[str], prefix: str = "", unprefixed: bool = False
) -> dict[str, float]:
    """Every numeric cell of ``table`` as a metric named by its row's key columns and its column."""
    metrics: dict[str, float] = {}
    for row in table.to_dict("records"):
        parts = [prefix] if prefix else []
        if not unprefixed:
            parts += [_key_part(k, row[k]) for k in keys if k in row]
        for column, value in row.items():
            number = _number(value) if column not in keys else None
            if number is not None:
                metrics["/".join([*parts, slug(column)])] = number
    return metrics


def json_metrics(node: Any, prefix: str = "") -> dict[str, float]:
    """Every number in a JSON document, named by its path (``planners/spap/decision_ms_median``)."""
    if isinstance(node, dict):
        out: dict[str, float] = {}
        for key, value in node.items():
            out.update(json_metrics(value, f"{prefix}/{slug(key)}" if prefix else slug(key)))
        return out
    number = _number(node) if not isinstance(node, str) else None
    return {prefix: number} if number is not None and prefix else {}


def with_unsafe_episodes(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with each row's unsafe episodes, when it gives only the safety rate."""
    if {"episodes", "safety_rate"} <= set(table.columns) and "unsafe_episodes" not in table.columns:
        table = table.assign(
            unsafe_episodes=(table["episodes"] * (1 - table["safety_rate"])).round()
        )
    return table


def claims_of(run_dir: Path) -> list[dict[str, Any]]:
    """The claims an experiment checked (its claims.json), or []."""
    path = Path(run_dir) / CLAIMS_FILE
    return json.loads(path.read_text()) if path.is_file() else []


def claim_tags(claims: list[dict[str, Any]]) -> dict[str, str]:
    """``claim.<slug of its text>`` = holds | does not hold, for every claim (filterable in MLflow)."""
    return {
        f"claim.{slug(c['text'])[:200]}": CLAIM_HOLDS if c["holds"] else CLAIM_FAILS for c in claims
    }


def provenance_tags(manifest: dict[str, Any], run_dir: Path) -> dict[str, str]:
    """Pipeline, commit, dirty flag, machine, SUMO and package versions, overrides, the run directory."""
    git = manifest.get("git") or {}
    versions = manifest.get("versions") or {}
    overrides = list(manifest.get("overrides") or [])
    tags = {
        "pipeline": str(manifest.get("pipeline", "?")),
        "commit": str(git.get("commit") or "unknown"),
        "dirty": str(git.get("dirty")).lower(),
        "cpu": str(manifest.get("cpu", "")),
        "cpu_count": str(manifest.get("cpu_count", "")),
        "host": str(manifest.get("host", "")),
        "sumo": str(versions.get("eclipse-sumo", "")),
        "started_utc": str(manifest.get("started_utc", "")),
        "finished_utc": str(manifest.get("finished_utc", "")),
        "run_dir": str(Path(run_dir).resolve()),
        "overrides": " ".join(overrides)[:MAX_PARAM_CHARS],
    }
    tags.update({f"version.{slug(name)}": str(v) for name, v in versions.items()})
    tags.update(
        {
            f"override.{key}": value[:MAX_PARAM_CHARS]
            for key, value in override_values(overrides).items()
        }
    )
    return {k: v for k, v in tags.items() if v != ""}


def override_values(overrides: list[str]) -> dict[str, str]:
    """``{"planner": "spap", ...}`` of a command line's ``key=value`` overrides (``+`` / ``~`` prefixes dropped)."""
    values = {}
    for item in overrides:
        key, sep, value = item.lstrip("+~").partition("=")
        if sep:
            values[key] = value
    return values


def main_table(run_dir: Path, pipeline: str) -> pd.DataFrame | None:
    """The main table of a run of ``pipeline`` (summary.csv, table1.csv, ...), or None when it has none."""
    name = MAIN_TABLES.get(pipeline, (None,))[0]
    path = Path(run_dir) / name if name else None
    return pd.read_csv(path) if path is not None and path.is_file() else None


def _files(
    run_dir: Path, limits: ArtifactLimits, with_episodes: bool
) -> tuple[list[Path], list[Path]]:
    """(files to copy, files to list by path): the run's result files and recordings."""
    top = [
        p
        for p in sorted(run_dir.iterdir())
        if p.is_file()
        and p.suffix in ARTIFACT_SUFFIXES
        and p.name not in NOT_ARTIFACTS
        and not p.name.startswith(".")
        and (with_episodes or p.name != "episodes.parquet")
    ]
    hydra = sorted((run_dir / ".hydra").glob("*.yaml")) if (run_dir / ".hydra").is_dir() else []
    recordings = (
        sorted((run_dir / "recordings").glob("*.rrd")) if (run_dir / "recordings").is_dir() else []
    )
    copied: list[Path] = []
    listed: list[Path] = []
    if len(recordings) > limits.recordings_copied_max:
        listed += recordings
        recordings = []
    for path in [*top, *hydra, *recordings]:
        (listed if path.stat().st_size > limits.file_copied_max_mb * 1e6 else copied).append(path)
    return copied, listed


def read_manifest(run_dir: Path) -> dict[str, Any] | None:
    """A finished run's manifest.json, or None."""
    path = Path(run_dir) / "manifest.json"
    return json.loads(path.read_text()) if path.is_file() else None


def run_content(
    run_dir: Path, limits: ArtifactLimits = ArtifactLimits(), child: bool = False
) -> RunContent:
    """Everything a finished run directory holds for the tracking store (an experiment's rows as children)."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest is None:
        raise FileNotFoundError(f"{run_dir} holds no manifest.json: it is not a finished run")
    pipeline = str(manifest.get("pipeline", "?"))
    content = RunContent(run_dir, pipeline, name=run_name(run_dir, manifest, child))
    content.params = params_of(manifest.get("config") or {})
    content.tags = provenance_tags(manifest, run_dir)
    content.metrics = {
        k: float(manifest[k])
        for k in ("wall_time_s", "rows_wall_time_s", "episodes")
        if _number(manifest.get(k)) is not None
    }
    table = main_table(run_dir, pipeline)
    if table is not None:
        table = with_unsafe_episodes(table)
        content.metrics.update(
            table_metrics(table, MAIN_TABLES[pipeline][1], unprefixed=pipeline == "sweep")
        )
        if pipeline == "sweep" and not table.empty:
            content.tags["planner"] = str(table["planner"].iloc[0])
    if pipeline in PAIRED_TABLES and (run_dir / PAIRED_TABLES[pipeline][0]).is_file():
        name, keys, prefix = PAIRED_TABLES[pipeline]
        content.metrics.update(table_metrics(pd.read_csv(run_dir / name), keys, prefix=prefix))
    if pipeline in NUMERIC_JSON and (run_dir / NUMERIC_JSON[pipeline]).is_file():
        content.metrics.update(
            json_metrics(json.loads((run_dir / NUMERIC_JSON[pipeline]).read_text()))
        )
    claims = claims_of(run_dir)
    content.tags[NOTE_TAG] = description(run_dir, pipeline, table)
    if claims:
        content.tags.update(claim_tags(claims))
        content.metrics["claims_held"] = float(sum(bool(c["holds"]) for c in claims))
        content.metrics["claims_checked"] = float(len(claims))
    content.files, content.listed = _files(run_dir, limits, with_episodes=not child)
    content.children = [
        run_content(run_dir / row, limits, child=True)
        for row in manifest.get("rows", [])
        if (run_dir / row / "manifest.json").is_file()
    ]
    content.children += [
        run_content(run_dir / job, limits)
        for job in manifest.get("jobs", [])  # a multirun's
        if (run_dir / job / "manifest.json").is_file()
    ]
    return content


NOTE_TAG = "mlflow.note.content"  # the description MLflow's UI shows (markdown)
EXPERIMENT_KIND_TAG = "mlflow.experimentKind"  # which view MLflow's UI opens an experiment in
EXPERIMENT_KIND = "custom_model_development"  # runs, metrics and tables, not GenAI traces
NOTE_MAX_CHARS = 20_000  # ours: a note is a summary; the tables are the run's files


def description(run_dir: Path, pipeline: str, table: pd.DataFrame | None) -> str:
    """A run's description in MLflow's UI: its main table as the pipeline wrote it (``<pipeline>.md``, or the
    summary), then its claims (``claims.md``), cut to ``NOTE_MAX_CHARS``."""
    parts = [f"**{pipeline}** run `{run_dir.name}`"]
    written = run_dir / f"{pipeline}.md"
    if written.is_file():
        parts.append(written.read_text().strip())
    elif table is not None and not table.empty:
        shown = [
            c
            for c in ("planner", "episodes", "safety_rate", "average_speed", "final_speed")
            if c in table
        ]
        rows = ["| " + " | ".join(shown) + " |", "|" + "---|" * len(shown)]
        rows += [
            "| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r) + " |"
            for r in table[shown].itertuples(index=False)
        ]
        parts.append("\n".join(rows))
    if (run_dir / "claims.md").is_file():
        parts.append((run_dir / "claims.md").read_text().strip())
    return "\n\n".join(parts)[:NOTE_MAX_CHARS]


def experiment_description(pipeline: str) -> str:
    """An MLflow experiment's description: what the pipeline makes and where its runs' files are."""
    from spap.config.experiments import EXPERIMENTS

    what = EXPERIMENTS[pipeline].title if pipeline in EXPERIMENTS else pipeline
    return (
        f"spap's `python -m pipelines.{pipeline}` runs ({what}). Each run's description holds its main "
        "table and claims; metrics hold each planner's safety rate and speeds with their 95 % intervals; "
        "an experiment's rows are its child runs. Columns worth showing: the metrics "
        "`<planner>/safety_rate`, `<planner>/average_speed`, `claims_held` (docs/tracking.md)."
    )


def run_name(run_dir: Path, manifest: dict[str, Any], child: bool = False) -> str:
    """A run's name in the UI: a row's own name, else ``pipeline:folder``."""
    run_dir = Path(run_dir)
    if child:
        return run_dir.name
    # a multirun job
    folder = f"{run_dir.parent.name}/{run_dir.name}" if run_dir.name.isdigit() else run_dir.name
    return f"{manifest.get('pipeline', '?')}:{folder}"
