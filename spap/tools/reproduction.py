"""docs/reproduction.md: what reproduces and why, generated from the published runs (never typed).

Sections: every claim the pipelines check (Table I, Fig. 2, Table II, the mechanism ablations),
then the paper's statements in its text, each with our verdict, its numbers and the run it comes
from, then the readings tried for what does not hold. A run not yet published is said to be missing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from spap.experiments.claims import Claim, real_time_claim
from spap.experiments.mechanism import interval_text

REPORTED = ("table1", "figure_p1", "table2", "mechanism")  # published runs the report reads, in its order
TITLES = {"table1": "Table I", "figure_p1": "Fig. 2", "table2": "Table II", "mechanism": "Mechanism (ours)"}
DEFAULT_REWARD_HORIZON_S = 1.0  # [s] conf/planner/spap.yaml's reward_horizon_s: the setting of Table I
ISSUE_UNCERTAIN_SPEED = "#21"  # the uncertain-S-speed reading, not landed yet


@dataclass(frozen=True)
class Published:
    """The published runs the report reads (``outputs/published/NAME/``)."""

    folder: Path

    def has(self, name: str) -> bool:
        return (self.folder / name / "manifest.json").is_file()

    def claims(self, name: str) -> list[str]:
        """The claim lines of a run's claims.md ("- **holds**: ...")."""
        return [line for line in (self.folder / name / "claims.md").read_text().splitlines() if line.startswith("- **")]

    def provenance(self, name: str) -> str:
        manifest = json.loads((self.folder / name / "manifest.json").read_text())
        commit = ((manifest.get("git") or {}).get("commit") or "unknown")[:10]
        overrides = " ".join(manifest.get("overrides", [])) or "none"
        return (f"`python -m pipelines.{name}` (overrides: `{overrides}`), {manifest.get('episodes', '?')} episodes "
                f"per row, commit {commit}, finished {manifest.get('finished_utc', '?')}; "
                f"files in `{self.folder / name}/`")


def _paired(published: Published) -> pd.DataFrame | None:
    path = published.folder / "mechanism" / "mechanism_paired.csv"
    return pd.read_csv(path) if path.is_file() else None


def _difference(paired: pd.DataFrame, a: str, b: str, horizon: float | None = None) -> pd.Series | None:
    rows = paired[(paired["a"] == a) & (paired["b"] == b)]
    if horizon is not None and (rows["reward_horizon_s"] >= 0).any():
        rows = rows[rows["reward_horizon_s"] == horizon]
    return None if rows.empty else rows.iloc[0]


def _text(row: pd.Series | None) -> str:
    if row is None:
        return "not measured"
    return (f"{interval_text(row.average_speed_diff, row.average_speed_diff_ci_low, row.average_speed_diff_ci_high)}"
            f" m/s ({row.identical_episodes} of {row.episodes} episodes identical)")


def _by_horizon(paired: pd.DataFrame, a: str, b: str) -> str:
    rows = paired[(paired["a"] == a) & (paired["b"] == b)]
    if rows.empty:
        return "not measured"
    return "; ".join(("" if r.reward_horizon_s < 0 else f"{r.reward_horizon_s:g} s: ") + _text(r)
                     for _, r in rows.iterrows())


def _significant(row: pd.Series | None) -> bool:
    return row is not None and row.average_speed_diff_ci_low > 0


def text_claims(published: Published) -> list[tuple[Claim, str]]:
    """The paper's statements in its text, judged on the published runs: (claim, the run it comes from)."""
    out: list[tuple[Claim, str]] = []
    paired = _paired(published)
    h = DEFAULT_REWARD_HORIZON_S
    if paired is not None:
        true_minus_uniform = _difference(paired, "spap", "spap_uniform", h)
        out.append((Claim("SPAP's gain comes from its probabilistic prediction: with true route probabilities it is "
                          "faster than with uniform ones (Sec. III-A: the ego 'may keep its speed or accelerate since "
                          "route 1 has the highest probability')", _significant(true_minus_uniform),
                          f"SPAP (true p) - SPAP (uniform p) at the {h:g} s reward horizon of Table I: "
                          f"{_text(true_minus_uniform)}; at every horizon: {_by_horizon(paired, 'spap', 'spap_uniform')}"),
                    "mechanism"))
        over_greedy = _difference(paired, "spap", "greedy", h)
        out.append((Claim("ExpectedReward (Alg. 3) adds speed over taking the largest safe action", _significant(over_greedy),
                          f"SPAP - Greedy at {h:g} s: {_text(over_greedy)}; at every horizon: "
                          f"{_by_horizon(paired, 'spap', 'greedy')}"), "mechanism"))
        for agg, plain, name in (("spap_agg", "spap", "SPAP"), ("mpc_agg", "mpc", "MPC")):
            gain = _difference(paired, agg, plain, h)
            out.append((Claim(f"{name}+agg is faster than {name}: knowing S's aggressiveness reduces the prediction's "
                              "uncertainty (Sec. IV)", _significant(gain), f"{name}+agg - {name}: {_text(gain)}"),
                        "mechanism"))
    table2 = published.folder / "table2" / "table2.csv"
    if table2.is_file():
        out.append((real_time_claim(pd.read_csv(table2)), "table2"))
    return out


def _lead_over_mpc(paired: pd.DataFrame) -> list[str]:
    """Where SPAP's lead over MPC comes from, as a sum of paired steps at Table I's reward horizon."""
    h = DEFAULT_REWARD_HORIZON_S
    steps = [("spap", "greedy", "ExpectedReward over the largest safe action (SPAP - Greedy)"),
             ("greedy", "mpc_no_comfort", "the largest safe grid action over MPC without comfort weights"),
             ("mpc_no_comfort", "mpc", "MPC without its comfort weights over MPC")]
    rows = [(label, _difference(paired, a, b, h)) for a, b, label in steps]
    total = _difference(paired, "spap", "mpc", h)
    lines = [f"SPAP - MPC at the {h:g} s reward horizon: {_text(total)}, which is the sum of:"]
    lines += [f"- {label}: {_text(row)}" for label, row in rows]
    known = [(label, row.average_speed_diff) for label, row in rows if row is not None]
    if known and total is not None:
        label, value = max(known, key=lambda item: abs(item[1]))
        lines += ["", f"The largest part is {label} ({value:+.3f} m/s of {total.average_speed_diff:+.3f})."]
    return lines


def _readings(published: Published) -> list[str]:
    paired = _paired(published)
    lines = ["## Readings tried for what does not hold", ""]
    if paired is None:
        return lines + ["The mechanism run is not published yet: `python -m pipelines.mechanism`, then "
                        "`python -m pipelines.publish mechanism=DIR`.", ""]
    lines += ["### Where SPAP's lead over MPC comes from", "", *_lead_over_mpc(paired), ""]
    lines += ["### The reward horizon of Q (ours: 1 s, calibrated; docs/scenario.md)", "",
              "With the reward horizon longer, the samples' entry points fall inside it and the probabilities "
              "can matter; what each horizon measured:", "",
              f"- SPAP - SPAP (uniform p): {_by_horizon(paired, 'spap', 'spap_uniform')}",
              f"- SPAP - Greedy: {_by_horizon(paired, 'spap', 'greedy')}",
              f"- SPAP - MPC+agg: {_by_horizon(paired, 'spap', 'mpc_agg')}", ""]
    lines += ["### Q readings: a Q that knows predictions adapt (`planner.reward_model`)", "",
              "Eq. 4 as written (`sampled`, the default) values each sample with a follow-up that knows the sample "
              "from now on, while SafetyEval brakes for the union of all entries until the sample shows itself. "
              "Two readings of ours reveal a sample only when Adapt would (S seen in the lane; for route 1, S seen "
              "outside it past the latest entry): `adaptive` keeps a union-safe follow-up until then; `recourse` "
              "keeps one follow-up common to every sample until its reveal, then each sample's best (a two-stage "
              "plan with recourse). Measured:", "",
              f"- adaptive - sampled: {_by_horizon(paired, 'spap_adaptive', 'spap')}",
              f"- adaptive - Greedy: {_by_horizon(paired, 'spap_adaptive', 'greedy')}",
              f"- recourse - sampled: {_by_horizon(paired, 'spap_recourse', 'spap')}",
              f"- recourse, true - uniform p: {_by_horizon(paired, 'spap_recourse', 'spap_recourse_uniform')}",
              f"- recourse - Greedy: {_by_horizon(paired, 'spap_recourse', 'greedy')}",
              f"- recourse - MPC+agg: {_by_horizon(paired, 'spap_recourse', 'mpc_agg')}",
              f"- SPAP+agg recourse - SPAP recourse: {_by_horizon(paired, 'spap_agg_recourse', 'spap_recourse')}", ""]
    lines += ["### Adapt and where S's first lane change happened (`prediction.adapt_first_change`)", "",
              "Our default lets Traj and Adapt use where S's first change was seen; Alg. 2 line 5 read literally "
              "passes the unadapted f_i. Forgetting it also breaks the step-to-step nesting of the union set that "
              "Theorem 3.1 relies on (a unit test shows the entry support's low end falling back). Measured "
              "(default minus forgetting):", "",
              f"- SPAP: {_by_horizon(paired, 'spap', 'spap_forget')}",
              f"- MPC: {_by_horizon(paired, 'mpc', 'mpc_forget')}", ""]
    lines += ["### Not measured yet", "",
              f"- S's speed uncertain (trajectory-level uncertainty, `scenario=uncertain_speed`): issue "
              f"{ISSUE_UNCERTAIN_SPEED}, still open.",
              "- A prediction that knows the two lane-change gaps share q_a (Eq. 8), which could change the +agg "
              "gains: not built yet.", ""]
    return lines


def render_report(published_dir: Path) -> str:
    """The whole of docs/reproduction.md from the runs in ``published_dir``."""
    published = Published(Path(published_dir))
    lines = ["# What reproduces, and why", "",
             "Generated by `python -m pipelines.publish` from the published runs in `outputs/published/` (do not "
             "edit by hand). A claim holds or not on our full-scale runs; speed orderings are judged on paired "
             "differences over the same episodes with 95 % intervals.", ""]
    summary = ["## Verdicts at a glance", "", "| claim | verdict | run |", "|---|---|---|"]
    body: list[str] = []
    for name in REPORTED:
        if not published.has(name):
            body += [f"## {TITLES[name]}", "", f"Not published yet (`python -m pipelines.{name}`, then "
                     f"`python -m pipelines.publish {name}=DIR`).", ""]
            continue
        claims = published.claims(name)
        body += [f"## {TITLES[name]}", "", f"Run: {published.provenance(name)}.", "", *claims, ""]
        for line in claims:
            verdict, text = line[4:].split("**: ", 1)
            summary.append(f"| {text.split('. ')[0]} | {verdict} | {TITLES[name]} |")
    statements = text_claims(published)
    body += ["## The paper's statements in its text", ""]
    for claim, source in statements:
        body.append(f"- **{'holds' if claim.holds else 'does not hold'}**: {claim.text}. {claim.evidence} "
                    f"(run: {TITLES[source]})")
        summary.append(f"| {claim.text.split(':')[0]} | {'holds' if claim.holds else 'does not hold'} | "
                       f"{TITLES[source]} |")
    body.append("")
    return "\n".join(lines + summary + [""] + body + _readings(published)).rstrip() + "\n"
