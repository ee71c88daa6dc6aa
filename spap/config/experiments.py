"""Every experiment and every published run, in one table that every other place reads.

The pipelines (``spap.experiments.pipeline``), the schemas Hydra validates (``spap.config.store``),
tracking (which commands it follows, which table it logs), publishing (which files, which page
section), the reproduction report (titles, order) and ``pipelines.reproduce`` take their lists from
here. Plain data, standard library only: the tracking agent reads it before anything heavy loads.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Experiment:
    """``python -m pipelines.NAME`` with ``conf/experiment/NAME.yaml``: rows of sweeps, then tables."""

    name: str
    module: str  # spap.experiments.<module>: rows(cfg), render(run_dir, episodes, config, name)
    schema: str  # its typed config, a class of spap.config.pipelines (registered as NAME_schema)
    title: str  # its name in tables and logs
    claims_title: str  # the heading of its claims.md
    files: tuple[str, ...]  # its result files besides claims.md and manifest.json
    main_table: str  # the table tracking logs and `pipelines.runs compare` reads
    row_columns: tuple[str, ...]  # the columns that name a row of the main table

    @property
    def published_files(self) -> tuple[str, ...]:
        """What a published copy of one of its runs holds."""
        return (*self.files, "claims.md", "claims.json", "manifest.json")


_OURS = "(our checks: the paper has no such experiment)"
# fmt: off
EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "table1", "table1", "Table1Config", "Table I", "Table I: the paper's claims on this run",
            ("table1.csv", "table1.md", "paired_vs_spap.csv", "by_route.csv"),
            "table1.csv", ("planner",),
        ),
        Experiment(
            "figure_p1", "figure_p1", "FigureP1Config", "Fig. 2",
            "Fig. 2: the paper's claims on this run",
            ("figure_p1.csv", "figure_p1.md", "figure_p1.png"), "figure_p1.csv", ("planner", "p1"),
        ),
        Experiment(
            "table2", "table2", "Table2Config", "Table II", "Table II: the paper's claims on this run",
            ("table2.csv", "table2.md", "time_cost.csv", "sampling.csv"),
            "table2.csv", ("planner", "n_samples"),
        ),
        Experiment(
            "mechanism", "mechanism", "MechanismConfig", "Mechanism",
            f"Mechanism: what each ablation measured on this run {_OURS}",
            ("mechanism.csv", "mechanism.md", "mechanism_paired.csv"),
            "mechanism.csv", ("variant", "reward_horizon_s"),
        ),
        # the mechanism's machinery (variants, horizons, comparisons) with S's speed uncertain
        Experiment(
            "uncertain_speed", "mechanism", "MechanismConfig", "Uncertain S speed",
            f"Uncertain S speed: what each comparison measured on this run {_OURS}",
            ("uncertain_speed.csv", "uncertain_speed.md", "uncertain_speed_paired.csv"),
            "uncertain_speed.csv", ("variant", "reward_horizon_s"),
        ),
        Experiment(
            "stress", "stress", "StressExperimentConfig", "Stress",
            f"Stress: where the guarantee ends on this run {_OURS}",
            ("stress.csv", "stress.md", "stress_margin.csv", "stress.png"),
            "stress.csv", ("perturbation", "size", "planner", "margin_m"),
        ),
    )
}
# fmt: on
BENCH = "bench"  # python -m pipelines.bench: published, tracked, but not an experiment of rows
BENCH_FILES = ("bench.json", "manifest.json")


@dataclass(frozen=True)
class PublishedRun:
    """A run published as ``NAME`` (``outputs/published/NAME/``, the report, a docs section if any)."""

    name: str
    pipeline: str  # an experiment's name, or BENCH
    title: str  # its heading in the report
    overrides: tuple[str, ...] = ()  # the reading it runs under: its manifest must hold these
    command: str = ""  # how the pages name the command that made it (default: the pipeline's)

    @property
    def is_variant(self) -> bool:
        """A run of an experiment under one of our readings, published beside the default one."""
        return bool(self.overrides)

    @property
    def shown_command(self) -> str:
        return self.command or f"python -m pipelines.{self.pipeline}"

    @property
    def files(self) -> tuple[str, ...]:
        return BENCH_FILES if self.pipeline == BENCH else EXPERIMENTS[self.pipeline].published_files


RECOURSE_OVERRIDE = "planner.reward_model=recourse"
UNCERTAIN_SPEED_OVERRIDE = "scenario=uncertain_speed"
PAPER_EXPERIMENTS = ("table1", "figure_p1", "table2")  # the paper's artefacts, in its order
UNCERTAIN_SPEED_HORIZONS_S = (1, 3, 8)  # [s] the reward horizons Table II is published at under it
# each paper artefact's run with the recourse Q
RECOURSE = {name: f"{name}_recourse" for name in PAPER_EXPERIMENTS}
UNCERTAIN_SPEED_TABLE2 = {h: f"table2_uncertain_speed_{h}s" for h in UNCERTAIN_SPEED_HORIZONS_S}
TRAFFIC_OVERRIDE = "scenario=traffic"  # K surrounding vehicles (docs/traffic.md); it sets K = 3
TRAFFIC_TABLE1 = {k: f"table1_traffic_{k}" for k in (2, 3)}  # Table I's runs in traffic, by K
TRAFFIC_MECHANISM = "mechanism_traffic_3"
TRAFFIC_TABLE2 = "table2_traffic_3"
# the mechanism's variants that plan in traffic (its reward-model variants reveal one vehicle's samples)
TRAFFIC_MECHANISM_VARIANTS = (
    "spap", "spap_uniform", "spap_noisy", "spap_agg", "spap_agg_uniform",
    "greedy", "greedy_agg", "mpc", "mpc_agg", "mpc_no_comfort",
)  # fmt: skip

# fmt: off
_runs = [
    PublishedRun("table1", "table1", "Table I", command="make reproduce  (python -m pipelines.table1)"),
    PublishedRun("figure_p1", "figure_p1", "Fig. 2"),
    PublishedRun("table2", "table2", "Table II"),
    PublishedRun("mechanism", "mechanism", "Mechanism (ours)"),
    *(
        PublishedRun(RECOURSE[name], name, f"{EXPERIMENTS[name].title}, recourse Q (ours)",
                     (RECOURSE_OVERRIDE,))
        for name in PAPER_EXPERIMENTS
    ),
    PublishedRun("table1_uncertain_speed", "table1", "Table I, S's speed uncertain (ours)",
                 (UNCERTAIN_SPEED_OVERRIDE,)),
    PublishedRun("uncertain_speed", "uncertain_speed",
                 "S's speed uncertain: N_s, box width, probabilities (ours)"),
    *(
        PublishedRun(name, "table2", f"Table II, S's speed uncertain, reward horizon {h} s (ours)",
                     (UNCERTAIN_SPEED_OVERRIDE, f"planner.reward_horizon_s={h}"))
        for h, name in UNCERTAIN_SPEED_TABLE2.items()
    ),
    PublishedRun("stress", "stress", "Beyond the paper: where the guarantee ends (ours)"),
    *(
        PublishedRun(name, "table1", f"Table I in traffic, K = {k} (ours)",
                     (TRAFFIC_OVERRIDE, f"scenario.vehicles={k}"))
        for k, name in TRAFFIC_TABLE1.items()
    ),
    PublishedRun(TRAFFIC_MECHANISM, "mechanism", "Mechanism in traffic, K = 3 (ours)",
                 (TRAFFIC_OVERRIDE, f"selected_variants=[{','.join(TRAFFIC_MECHANISM_VARIANTS)}]")),
    PublishedRun(TRAFFIC_TABLE2, "table2", "Table II in traffic, K = 3 (ours)", (TRAFFIC_OVERRIDE,)),
    PublishedRun(BENCH, BENCH, "Benchmarks"),
]
# fmt: on
PUBLISHED: dict[str, PublishedRun] = {run.name: run for run in _runs}  # in the report's order
TRACKED_PIPELINES = ("sweep", *EXPERIMENTS, BENCH, "replay")  # the commands that log to MLflow


def experiment_of(name: str) -> str:
    """The pipeline a published run ``name`` comes from."""
    return PUBLISHED[name].pipeline
