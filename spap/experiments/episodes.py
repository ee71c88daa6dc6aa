"""Episodes of a run worth watching: the largest paired differences between two planners, the unsafe ones,
or those matching a filter on the episode's own columns; each with its replay command.

    python -m pipelines.episodes run=DIR [compare=[spap,mpc_agg]] [metric=average_speed] [top=5]
                                 [where="route == 2 and q_a > 0.5"] [unsafe=false] [out=DIR/episodes_found.csv]

Planners are named by their config name (``spap``) or their table name (``SPAP``). Without ``compare``:
a run of one or two planners compares them; a run of more (Table I) compares SPAP with the fastest other
planner on the run's episodes (its closest rival: the pair whose differences say most about SPAP).
Episodes are paired on their id (and, in Fig. 2's runs, on the point p1, p2, p3 they belong to).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from spap.config.paths import shown_path
from spap.errors import ConfigError
from spap.sweep.saved import read_episodes

PAIR_KEYS = [
    "episode",
    "p1",
    "p2",
    "p3",
]  # the same episode: its id and the route prior it was drawn under
SHOWN = [
    "route",
    "routes",  # every vehicle's, in traffic
    "q_a",
    "lc1_m",
    "lc2_m",
    "s_gap0_m",
    "s_v0_mps",
    "ego_v0_mps",
]  # what the episode is
NUMERIC_KINDS = "ifub"  # numpy kinds a metric may be: integer, float, unsigned, bool


@dataclass(frozen=True)
class Query:
    """What to look for in a run."""

    run: Path
    planners: list[str]  # one or two planners (config or table names)
    metric: str = "average_speed"  # a numeric episode column
    top: int = 5  # [episodes] per direction
    where: str = ""  # a pandas query over the episode columns
    unsafe: bool = False  # only episodes where one of the planners was unsafe
    # {config name: table name}; None: read from the run's manifests
    names: dict[str, str] | None = None


def planner_names(run: Path) -> dict[str, str]:
    """{config name: table name} of the planners of a run (a sweep, or an experiment's rows)."""
    names = {}
    for manifest in [run / "manifest.json", *sorted(run.glob("rows/**/manifest.json"))]:
        if manifest.is_file():
            planner = json.loads(manifest.read_text())["config"].get("planner") or {}
            if "name" in planner and "display_name" in planner:
                names[planner["name"]] = planner["display_name"]
    return names


DEFAULT_FOCUS = (
    "spap"  # without compare=, in a run of more than two planners: this one against its rival
)


def default_planners(run: Path) -> list[str]:
    """The planners ``compare`` defaults to (config names): the run's one or two, else SPAP and the fastest
    other planner by mean average speed."""
    names = planner_names(run)
    if len(names) <= 2:
        return list(names)
    if DEFAULT_FOCUS not in names:
        raise ConfigError(
            "compare",
            None,
            f"one or two planners of run {run} (it has {len(names)} and no {DEFAULT_FOCUS} to default to): "
            + ", ".join(names),
        )
    episodes = read_episodes(run)
    speeds = episodes.groupby("planner")["average_speed"].mean()
    others = {k: v for k, v in names.items() if k != DEFAULT_FOCUS and v in speeds.index}
    rival = max(others, key=lambda k: speeds[others[k]])
    return [DEFAULT_FOCUS, rival]


def replay_run(run: Path, planner: str, episode_row: pd.Series) -> Path:
    """The directory to give replay for this episode: the run itself (a sweep, or an experiment with
    ``rows/<planner>``), or, in Fig. 2's layout, the point's ``rows/p1_<p1>``."""
    point = run / "rows" / f"p1_{episode_row.get('p1', 0.0):.3f}"
    return point if (point / planner / "manifest.json").is_file() else run


def _load(query: Query) -> tuple[pd.DataFrame, dict[str, str]]:
    """The run's episodes and {config name: table name} of the planners asked for."""
    episodes = read_episodes(query.run)
    names = query.names if query.names is not None else planner_names(query.run)
    config_of = {
        **{k: k for k in names},
        **{v: k for k, v in names.items()},
    }  # either name -> config name
    for planner in query.planners:
        if planner not in config_of or names[config_of[planner]] not in set(episodes["planner"]):
            raise ConfigError(
                "compare",
                query.planners,
                f"planners of run {query.run}: {', '.join(f'{k} ({v})' for k, v in names.items())}",
            )
    if query.metric not in episodes or episodes[query.metric].dtype.kind not in NUMERIC_KINDS:
        numeric = [c for c in episodes.columns if episodes[c].dtype.kind in NUMERIC_KINDS]
        raise ConfigError("metric", query.metric, f"a numeric episode column: {', '.join(numeric)}")
    return episodes, {config_of[p]: names[config_of[p]] for p in query.planners}


def _filtered(episodes: pd.DataFrame, where: str) -> pd.DataFrame:
    if not where:
        return episodes
    try:
        return episodes.query(where)
    except Exception as exc:  # an unknown column, a syntax error
        columns = ", ".join(c for c in episodes.columns if c not in ("planner",))
        raise ConfigError(
            "where",
            where,
            f"a filter on the episode columns ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0]}); columns: {columns}",
        ) from None


def find(query: Query) -> pd.DataFrame:
    """The episodes worth watching, one row each, with the replay command."""
    episodes, shown = _load(query)
    names = list(shown)
    tables = {p: episodes[episodes["planner"] == shown[p]] for p in names}
    first = tables[names[0]]
    keys = [k for k in PAIR_KEYS if k in first]
    base = first[keys + [c for c in SHOWN if c in first]]
    merged = base.copy()
    for p in names:
        part = tables[p][keys + [query.metric, "safe"]].rename(
            columns={query.metric: f"{query.metric}_{p}", "safe": f"safe_{p}"}
        )
        merged = merged.merge(part, on=keys, how="inner")
    merged = _filtered(merged, query.where)
    if query.unsafe:
        merged = merged[~merged[[f"safe_{p}" for p in names]].all(axis=1)]
    if len(names) == 2:
        a, b = names
        merged["difference"] = merged[f"{query.metric}_{a}"] - merged[f"{query.metric}_{b}"]
        order = merged.sort_values("difference", kind="stable")
        picked = pd.concat(
            [
                order.tail(query.top).iloc[::-1].assign(why=f"{a} most above {b}"),
                order.head(query.top).assign(why=f"{a} most below {b}"),
            ]
        )
        picked = picked.drop_duplicates(subset=keys)
    else:
        picked = (
            merged.sort_values(f"{query.metric}_{names[0]}", kind="stable")
            .head(query.top)
            .assign(why=f"lowest {query.metric}")
        )
    picked = picked.reset_index(drop=True)
    picked["replay"] = [
        replay_command(replay_run(query.run, names[0], row), int(row["episode"]), names)
        for _, row in picked.iterrows()
    ]
    return picked


def replay_command(run: Path, episode: int, planners: list[str]) -> str:
    """The command that replays ``episode`` of ``run`` with ``planners`` on one timeline."""
    which = f"planners=[{','.join(planners)}]" if len(planners) > 1 else f"planner={planners[0]}"
    return f"python -m pipelines.replay run={shown_path(run)} episode={episode} {which}"


def format_found(found: pd.DataFrame, metric: str) -> str:
    """A markdown table of ``find``'s rows."""
    shown = [c for c in found.columns if c not in ("replay",)]
    lines = ["| " + " | ".join(shown) + " | replay |", "|" + "---|" * (len(shown) + 1)]
    for _, row in found.iterrows():
        cells = [f"{row[c]:.3f}" if isinstance(row[c], float) else str(row[c]) for c in shown]
        lines.append("| " + " | ".join(cells) + f" | `{row['replay']}` |")
    return "\n".join(lines)
