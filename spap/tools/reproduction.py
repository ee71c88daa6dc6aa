"""docs/reproduction.md: what reproduces and why, generated from the published runs (never typed).

Sections: every claim the pipelines check (Table I, Fig. 2, Table II, the mechanism ablations),
then the paper's statements in its text, each with our verdict, its numbers and the run it comes
from, then the readings tried for what does not hold. A run not yet published is said to be missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from spap.config.experiments import (
    BENCH,
    PAPER_EXPERIMENTS,
    PUBLISHED,
    RECOURSE,
    UNCERTAIN_SPEED_OVERRIDE,
)
from spap.config.paths import CONF_DIR
from spap.config.pipelines import reading_pairs
from spap.config.planners import SpapPlannerConfig
from spap.experiments.claims import Claim, real_time_claim, verdict
from spap.experiments.paper import paper_table1
from spap.tools.published import (
    Published,
    by_horizon,
    difference,
    difference_text,
    publish_command,
    sampling_reading,
    significant,
    spap_minus_text,
)
from spap.tools.stress_reading import stress_reading
from spap.tools.traffic_reading import traffic_reading

# the runs with S's speed uncertain: the experiment of its own, and the paper's under its override
UNCERTAIN_SPEED = tuple(
    name
    for name, run in PUBLISHED.items()
    if run.pipeline == "uncertain_speed" or UNCERTAIN_SPEED_OVERRIDE in run.overrides
)
REPORTED = tuple(name for name, run in PUBLISHED.items() if run.pipeline != BENCH)  # in its order
TITLES = {name: run.title for name, run in PUBLISHED.items()}
# [s] SPAP's default: the setting of Table I
DEFAULT_REWARD_HORIZON_S = SpapPlannerConfig.reward_horizon_s
MECHANISM_CONFIG = CONF_DIR / "experiment" / "mechanism.yaml"  # its variants and readings


@dataclass(frozen=True)
class Readings:
    """The mechanism run's comparisons the report reads, by role (``readings`` in its config)."""

    roles: dict[str, list[tuple[str, str, str]]]

    @classmethod
    def load(cls, path: Path = MECHANISM_CONFIG) -> Readings:
        config = OmegaConf.to_container(OmegaConf.load(path))
        assert isinstance(config, dict)
        labels = {name: spec.get("label", name) for name, spec in config["variants"].items()}
        return cls(
            {
                role: [
                    (a, b, label or f"{labels[a]} - {labels[b]}")
                    for a, b, label in reading_pairs(v)
                ]
                for role, v in config["readings"].items()
            }
        )

    def pair(self, role: str) -> tuple[str, str]:
        """The one comparison of ``role`` (A, B)."""
        ((a, b, _),) = self.roles[role]
        return a, b

    def lines(self, paired: pd.DataFrame, role: str) -> list[str]:
        """One bullet per comparison of ``role``: its label and A - B at every horizon."""
        return [f"- {label}: {by_horizon(paired, a, b)}" for a, b, label in self.roles[role]]


def _paired(published: Published) -> pd.DataFrame | None:
    path = published.folder / "mechanism" / "mechanism_paired.csv"
    return pd.read_csv(path) if path.is_file() else None


def text_claims(published: Published) -> list[tuple[Claim, str]]:
    """The paper's statements in its text, judged on the published runs: (claim, the run it comes from)."""
    out: list[tuple[Claim, str]] = []
    paired = _paired(published)
    h = DEFAULT_REWARD_HORIZON_S
    readings = Readings.load()
    if paired is not None:
        with_p, without_p = readings.pair("probabilities")
        true_minus_uniform = difference(paired, with_p, without_p, h)
        out.append(
            (
                Claim(
                    "SPAP's gain comes from its probabilistic prediction (Sec. III-A)",
                    significant(true_minus_uniform),
                    "the paper: the ego 'may keep its speed or accelerate since route 1 has the highest "
                    "probability'; if so, SPAP with the true route probabilities is faster than with uniform ones. "
                    f"SPAP (true p) - SPAP (uniform p) at the {h:g} s reward horizon of Table I: "
                    f"{difference_text(true_minus_uniform)}; at every horizon: {by_horizon(paired, with_p, without_p)}",
                ),
                "mechanism",
            )
        )
        spap, greedy = readings.pair("expected_reward")
        ((*_, label),) = readings.roles["expected_reward"]
        over_greedy = difference(paired, spap, greedy, h)
        out.append(
            (
                Claim(
                    "ExpectedReward (Alg. 3) adds speed over taking the largest safe action",
                    significant(over_greedy),
                    f"{label} at {h:g} s: {difference_text(over_greedy)}; at every horizon: "
                    f"{by_horizon(paired, spap, greedy)}",
                ),
                "mechanism",
            )
        )
        paper = paper_table1().set_index("planner")["average_speed"]
        for agg, plain, name in readings.roles["agg_gains"]:
            gain = difference(paired, agg, plain, h)
            out.append(
                (
                    Claim(
                        f"{name}+agg is faster than {name}: knowing S's aggressiveness reduces the prediction's "
                        "uncertainty (Sec. IV)",
                        significant(gain),
                        f"{name}+agg - {name}: {difference_text(gain)}; the paper's Table I: "
                        f"{paper[name + '+agg'] - paper[name]:+.2f} m/s",
                    ),
                    "mechanism",
                )
            )
    table2 = published.folder / "table2" / "table2.csv"
    if table2.is_file():
        out.append((real_time_claim(pd.read_csv(table2)), "table2"))
    return out


def _lead_over_mpc(paired: pd.DataFrame, readings: Readings) -> list[str]:
    """Where SPAP's lead over MPC comes from, as a sum of paired steps at Table I's reward horizon."""
    h = DEFAULT_REWARD_HORIZON_S
    rows = [(label, difference(paired, a, b, h)) for a, b, label in readings.roles["lead_parts"]]
    total = difference(paired, *readings.pair("lead_over_mpc"), h)
    lines = [
        f"SPAP - MPC at the {h:g} s reward horizon: {difference_text(total)}, which is the sum of:"
    ]
    lines += [f"- {label}: {difference_text(row)}" for label, row in rows]
    known = [(label, row.average_speed_diff) for label, row in rows if row is not None]
    if known and total is not None:
        label, value = max(known, key=lambda item: abs(item[1]))
        lines += [
            "",
            f"The largest part is {label} ({value:+.3f} m/s of {total.average_speed_diff:+.3f}).",
        ]
    return lines


def _readings(published: Published) -> list[str]:
    paired = _paired(published)
    readings = Readings.load()
    lines = ["## Readings tried for what does not hold", "", *sampling_reading(published)]
    if paired is None:
        return lines + [
            "The mechanism run is not published yet: `python -m pipelines.mechanism`, then "
            "`python -m pipelines.publish mechanism=DIR`.",
            "",
            *_recourse_at_full_scale(published),
            *_not_measured(published),
        ]
    lines += [
        "### Where SPAP's lead over MPC comes from",
        "",
        *_lead_over_mpc(paired, readings),
        "",
    ]
    lines += [
        "### The reward horizon of Q (ours: 1 s, calibrated; docs/scenario.md)",
        "",
        "With the reward horizon longer, the samples' entry points fall inside it and the probabilities "
        "can matter; what each horizon measured:",
        "",
        *readings.lines(paired, "reward_horizon"),
        "",
    ]
    lines += [
        "### Q readings: a Q that knows predictions adapt (`planner.reward_model`)",
        "",
        "Eq. 4 as written (`sampled`, the default) values each sample with a follow-up that knows the sample "
        "from now on, while SafetyEval brakes for the union of all entries until the sample shows itself. "
        "Two readings of ours reveal a sample only when Adapt would (S seen in the lane; for route 1, S seen "
        "outside it past the latest entry): `adaptive` keeps a union-safe follow-up until then; `recourse` "
        "keeps one follow-up common to every sample until its reveal, then each sample's best (a two-stage "
        "plan with recourse). Measured:",
        "",
        *readings.lines(paired, "reward_model"),
        "",
    ]
    lines += _recourse_at_full_scale(published)
    lines += [
        "### Adapt and where S's first lane change happened (`prediction.adapt_first_change`)",
        "",
        "Our default lets Traj and Adapt use where S's first change was seen; Alg. 2 line 5 read literally "
        "passes the unadapted f_i. Forgetting it also breaks the step-to-step nesting of the union set that "
        "Theorem 3.1 relies on (a unit test shows the entry support's low end falling back). Measured "
        "(default minus forgetting):",
        "",
        *readings.lines(paired, "adapt_first_change"),
        "",
    ]
    paper = paper_table1().set_index("planner")["average_speed"]
    lines += [
        "### The +agg gains and the two gaps' shared q_a (`prediction=shared_q`)",
        "",
        "Our prediction treats the two lane-change gaps as independent draws of Eq. 8, while the truth shares "
        "one q_a; `prediction=shared_q` lets Adapt narrow the second gap once the first is seen (q_a must "
        "be one that first gap allows). If the +agg gains come from q_a's information, they shrink when the "
        "plain planners already learn it this way. Measured:",
        "",
        *readings.lines(paired, "shared_q"),
        f"- the paper's Table I: SPAP+agg - SPAP {paper['SPAP+agg'] - paper['SPAP']:+.2f} m/s, "
        f"MPC+agg - MPC {paper['MPC+agg'] - paper['MPC']:+.2f} m/s",
        "",
    ]
    return lines + _not_measured(published)


def _not_measured(published: Published) -> list[str]:
    missing = [
        TITLES[name] for name in (*RECOURSE.values(), *UNCERTAIN_SPEED) if not published.has(name)
    ]
    lines = ["### Not measured yet", ""]
    lines += (
        [
            f"- {', '.join(missing)} at full scale: not published yet (S's speed uncertain: "
            "`scenario=uncertain_speed`)."
        ]
        if missing
        else ["- Nothing: every run the report reads is published."]
    )
    return lines + [""]


def _speeds(table: pd.DataFrame, planner: str) -> str:
    row = table.set_index("planner").loc[planner]
    return f"{row.average_speed:.2f} / {row.final_speed:.2f}"


def _recourse_at_full_scale(published: Published) -> list[str]:
    """Table I, Fig. 2 and Table II with the recourse Q beside the default (sampled) Q: claims and speeds."""
    pairs = [
        (name, RECOURSE[name])
        for name in PAPER_EXPERIMENTS
        if published.has(name) and published.has(RECOURSE[name])
    ]
    if not pairs:
        return []
    lines = [
        "### Table I, Fig. 2 and Table II with the recourse Q (`planner.reward_model=recourse`)",
        "",
        "The same experiments, same seed and episodes, with SPAP's Q read as a plan with recourse; IDM and MPC "
        "rows are the default's. Claims that hold:",
        "",
        "| experiment | default Q (`sampled`) | recourse Q |",
        "|---|---|---|",
    ]
    default_total = recourse_total = 0
    lost: list[str] = []
    for name, variant in pairs:
        default, recourse = published.holding(name), published.holding(variant)
        default_total, recourse_total = default_total + len(default), recourse_total + len(recourse)
        lost += [f"{TITLES[name]}: {claim}" for claim in sorted(default - recourse)]
        lines.append(
            f"| {TITLES[name]} | {len(default)} of {len(published.claims(name))} | "
            f"{len(recourse)} of {len(published.claims(variant))} |"
        )
    uneven = [TITLES[n] for n, v in pairs if len(published.claims(n)) != len(published.claims(v))]
    lines.append("")
    if uneven:
        lines += [
            f"{', '.join(uneven)}: the two runs check different sets of claims (a run made before a claim "
            "was added does not check it; the text's statements below judge it on the default's files).",
            "",
        ]
    both = {name for name, _ in pairs}
    runs = {
        name: (("default", name), ("recourse", RECOURSE[name])) for name in both
    }  # (which Q, published name)
    if "table1" in both:
        tables = {q: published.table(n, "table1.csv") for q, n in runs["table1"]}
        gaps = {
            q: published.table(n, "paired_vs_spap.csv").set_index("planner").loc["MPC+agg"]
            for q, n in runs["table1"]
        }
        lines += [
            "Table I, average / final speed (m/s): "
            + "; ".join(
                f"{p} {_speeds(tables['default'], p)} (default), {_speeds(tables['recourse'], p)} "
                f"(recourse)"
                for p in ("SPAP", "SPAP+agg")
            )
            + "; SPAP - MPC+agg (paired): "
            + ", ".join(f"{spap_minus_text(g)} m/s ({q})" for q, g in gaps.items())
            + ".",
            "",
        ]
    if "table2" in both:
        trend = []
        for q, n in runs["table2"]:
            t = published.table(n, "table2.csv").set_index("n_samples")["average_speed"]
            trend.append(
                f"{q}: "
                + ", ".join(f"{v:.3f}" for v in t)
                + f" at N_s = {', '.join(str(k) for k in t.index)}"
            )
        lines += [
            "Table II, SPAP's average speed (m/s): " + "; ".join(trend) + ".",
            "",
            *sampling_reading(published, RECOURSE["table2"], ", recourse Q"),
        ]
    lost_text = (
        f"; it loses {'; '.join(lost)}" if lost else "; it loses none that holds with the default"
    )
    better = recourse_total > default_total and not lost
    verdict = (
        "the recourse Q reproduces more of the paper's claims"
        if better
        else "the recourse Q does not reproduce more of the paper's claims without losing one"
    )
    lines += [
        f"In all: {default_total} claims hold with the default Q, {recourse_total} with the recourse Q"
        f"{lost_text}. So {verdict}; the default is `{SpapPlannerConfig.reward_model.name}`.",
        "",
    ]
    return lines


def render_report(published_dir: Path) -> str:
    """The whole of docs/reproduction.md from the runs in ``published_dir``."""
    published = Published(Path(published_dir))
    lines = [
        "# What reproduces, and why",
        "",
        "Generated by `python -m pipelines.publish` from the published runs in `outputs/published/` (do not "
        "edit by hand). A claim holds or not on our full-scale runs; speed orderings are judged on paired "
        "differences over the same episodes with 95 % intervals.",
        "",
    ]
    summary = ["## Verdicts at a glance", "", "| claim | verdict | run |", "|---|---|---|"]
    body: list[str] = []
    for name in REPORTED:
        if not published.has(name):
            body += [f"## {TITLES[name]}", "", f"Not published yet ({publish_command(name)}).", ""]
            continue
        claims = published.claims(name)
        lines_of = [f"- **{verdict(c)}**: {c.text}. {c.evidence}" for c in claims]
        body += [f"## {TITLES[name]}", "", f"Run: {published.provenance(name)}.", "", *lines_of, ""]
        summary += [f"| {c.text} | {verdict(c)} | {TITLES[name]} |" for c in claims]
    statements = text_claims(published)
    body += ["## The paper's statements in its text", ""]
    for claim, source in statements:
        body.append(
            f"- **{'holds' if claim.holds else 'does not hold'}**: {claim.text}. {claim.evidence} "
            f"(run: {TITLES[source]})"
        )
        summary.append(
            f"| {claim.text} | {'holds' if claim.holds else 'does not hold'} | {TITLES[source]} |"
        )
    body.append("")
    beyond = stress_reading(published.folder / "stress") if published.has("stress") else []
    traffic = traffic_reading(published)
    return (
        "\n".join(lines + summary + [""] + body + _readings(published) + beyond + traffic).rstrip()
        + "\n"
    )
