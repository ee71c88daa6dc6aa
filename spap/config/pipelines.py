"""Typed schemas of the pipelines' primary configs: sweep, the experiments, bench and replay.

``conf/sweep.yaml``, ``conf/experiment/*.yaml``, ``conf/bench.yaml`` and ``conf/replay.yaml``
name these in their ``defaults``; the checks run in ``__post_init__`` (``spap.config.typed.to_schema``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import MISSING

from spap.config.checks import require
from spap.config.paths import group_options
from spap.config.planners import PlannerConfig, RewardModel
from spap.config.plugins import typed_node
from spap.config.schema import (
    MAX_VEHICLES,
    AggressivenessConfig,
    BackendConfig,
    OnFailure,
    PredictionBase,
    PredictionConfig,
    ScenarioConfig,
    StressConfig,
    TrackingConfig,
)

RECORD_MODES = ("unsafe", "none", "all")


@dataclass
class RunSettings:
    """What every run made of sweeps shares: the groups its episodes are drawn and planned with, the root
    seed, progress bars and recordings (a sweep, an experiment's rows, the bench's timings)."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    # typed by its class's config_class (spap.config.plugins)
    prediction: Any = field(default_factory=dict)
    aggressiveness: AggressivenessConfig = field(default_factory=AggressivenessConfig)
    # perturbations of the theorem's assumptions (docs/stress.md); none by default
    stress: StressConfig = field(default_factory=StressConfig)
    backend: BackendConfig = field(default_factory=BackendConfig)
    # where the run is logged (spap.tracking)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    seed: int = 0  # [-] root seed; episode K uses SeedSequence([seed, K])
    progress: bool = True  # show a progress bar on stderr
    record: Any = "unsafe"  # rerun recordings: unsafe | none | all | [ids]
    record_cap: int = 20  # [files] at most this many recordings for record=unsafe

    def __post_init__(self) -> None:
        self.prediction = typed_node("prediction", self.prediction, PredictionBase)
        self.stress.check_with(self.scenario)
        require(self.seed >= 0, "seed", self.seed, "a non-negative integer")
        require(self.record_cap >= 0, "record_cap", self.record_cap, ">= 0")
        if isinstance(self.record, (list, tuple)):
            self.record = list(self.record)
        else:
            require(
                self.record in RECORD_MODES,
                "record",
                self.record,
                f"one of {', '.join(RECORD_MODES)} or a list of episode ids",
            )


@dataclass
class SweepSettings(RunSettings):
    """A run of a set number of episodes over worker processes: a sweep, or each row of an experiment."""

    episodes: int = 1000  # [episodes] ids 0 .. episodes-1
    n_jobs: int = 2  # [processes]
    resume: bool = False  # finish an interrupted run in the same hydra.run.dir
    # code raising on an episode: stop | carry_on (docs/failures.md)
    on_failure: OnFailure = OnFailure.stop

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.episodes > 0, "episodes", self.episodes, "a positive number of episodes")
        require(self.n_jobs >= 1, "n_jobs", self.n_jobs, "a positive number of worker processes")
        if isinstance(self.record, list):
            require(
                all(
                    isinstance(i, int) and not isinstance(i, bool) and 0 <= i < self.episodes
                    for i in self.record
                ),
                "record",
                self.record,
                f"episode ids in [0, {self.episodes - 1}]",
            )


@dataclass
class SweepConfig(SweepSettings):
    """Top-level config of ``python -m pipelines.sweep``."""

    # typed by its class's config_class (spap.config.plugins)
    planner: Any = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.planner = typed_node("planner", self.planner, PlannerConfig)
        super().__post_init__()


def check_planners(planners: list[str]) -> None:
    """A run's ``planners``: a non-empty list of planner config names, none repeated."""
    known = group_options("planner")
    require(len(planners) > 0, "planners", planners, f"a non-empty list of {', '.join(known)}")
    for name in planners:
        require(name in known, "planners", planners, f"names from {', '.join(known)}")
    require(len(set(planners)) == len(planners), "planners", planners, "no repeated names")


# ------------------------------------------------------------------------------ experiments
@dataclass
class ExperimentConfig(SweepSettings):
    """Settings shared by Table I, Fig. 2 and Table II: every row is a sweep with these groups.

    ``planner`` holds planner-key overrides (``planner.n_samples=100``) applied to every row whose
    planner has that key.
    """

    planner: dict[str, Any] = field(default_factory=dict)
    # planner config names (conf/planner/NAME.yaml)
    planners: list[str] = field(default_factory=list)
    episodes: int = 10000  # [episodes] per row

    def __post_init__(self) -> None:
        super().__post_init__()
        check_planners(list(self.planners))


@dataclass
class Table1Config(ExperimentConfig):
    """``python -m pipelines.table1``: every planner on the same episodes."""


@dataclass
class FigureP1Config(ExperimentConfig):
    """``python -m pipelines.figure_p1``: p = (p1, 1 - p3 - p1, p3) for each p1."""

    p1_values: list[float] = field(default_factory=lambda: [round(0.1 * k, 10) for k in range(9)])
    p3: float = 0.2  # [-] paper Fig. 2

    def __post_init__(self) -> None:
        super().__post_init__()
        require(0.0 <= self.p3 <= 1.0, "p3", self.p3, "a probability in [0, 1]")
        require(len(self.p1_values) >= 1, "p1_values", list(self.p1_values), "a non-empty list")
        for p1 in self.p1_values:
            require(
                0.0 <= p1 <= 1.0 - self.p3 + 1e-9,
                "p1_values",
                list(self.p1_values),
                f"values in [0, 1 - p3] = [0, {1.0 - self.p3:g}]",
            )


@dataclass
class Table2Config(ExperimentConfig):
    """``python -m pipelines.table2``: SPAP for each N_s at fixed route probabilities."""

    n_samples_values: list[int] = field(default_factory=lambda: [10, 25, 50, 100, 200])
    timing_episodes: int = 40  # [episodes] per N_s, timed in one process after the sweeps
    timing_rounds: int = 4  # [-] interleaved slices of those episodes
    # [episodes] of the sampling check after the sweeps (0: none)
    sampling_check_episodes: int = 100
    sampling_check_reference: int = 1000  # [-] samples per action of the check's reference SPAP
    sampling_check_resamples: int = 20  # [-] subsets of N_s samples per decision and N_s

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            len(self.n_samples_values) >= 1 and all(n >= 1 for n in self.n_samples_values),
            "n_samples_values",
            list(self.n_samples_values),
            "a non-empty list of integers >= 1",
        )
        require(self.timing_episodes >= 1, "timing_episodes", self.timing_episodes, ">= 1")
        require(
            1 <= self.timing_rounds <= self.timing_episodes,
            "timing_rounds",
            self.timing_rounds,
            f"in [1, timing_episodes] = [1, {self.timing_episodes}]",
        )
        require(
            self.sampling_check_episodes >= 0,
            "sampling_check_episodes",
            self.sampling_check_episodes,
            ">= 0 (0 skips the check)",
        )
        largest = max(self.n_samples_values)
        require(
            self.sampling_check_reference >= largest,
            "sampling_check_reference",
            self.sampling_check_reference,
            f">= the largest N_s ({largest})",
        )
        require(
            self.sampling_check_resamples >= 1,
            "sampling_check_resamples",
            self.sampling_check_resamples,
            ">= 1",
        )


# a variant's own; others: planner
def selected_entries(entries: dict[str, Any], chosen: list[str], key: str) -> dict[str, Any]:
    """``entries`` restricted to the names ``chosen`` (the config key ``key``; empty: all of them), each of
    which must be one of them."""
    for name in chosen:
        require(name in entries, key, list(chosen), f"names from {', '.join(entries)}")
    return {k: v for k, v in entries.items() if not chosen or k in chosen}


VARIANT_KEYS = ("planner", "prediction", "prediction_keys", "scenario_keys", "label")


@dataclass
class MechanismConfig(ExperimentConfig):
    """``python -m pipelines.mechanism``: where SPAP's lead comes from (paired ablations, per reward horizon).

    ``variants`` maps a row name to its planner config, optionally its prediction config, prediction keys,
    scenario keys (``scenario_keys``: e.g. S's speed box), and any planner keys; a variant whose planner has
    ``reward_horizon_s`` runs once per ``reward_horizons_s``.
    ``comparisons`` lists [A, B] pairs of variants: A - B on the same episodes, at each horizon.
    ``readings`` names the comparisons docs/reproduction.md reads, by role: a pair [A, B] or
    [A, B, label], or a list of them (see ``reading_pairs``); each must be one of ``comparisons``.
    """

    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    reward_horizons_s: list[float] = field(default_factory=lambda: [1.0, 3.0, 8.0])
    comparisons: list[list[str]] = field(default_factory=list)
    # run only these (empty: all); comparisons follow
    selected_variants: list[str] = field(default_factory=list)
    readings: dict[str, Any] = field(default_factory=dict)  # role -> comparisons the report reads

    def __post_init__(self) -> None:
        planners, predictions = group_options("planner"), group_options("prediction")
        self.variants = selected_entries(self.variants, self.selected_variants, "selected_variants")
        if self.selected_variants:
            self.comparisons = [p for p in self.comparisons if all(v in self.variants for v in p)]
        require(
            len(self.variants) > 0,
            "variants",
            dict(self.variants),
            "a non-empty mapping name -> {planner: ...}",
        )
        for name, spec in self.variants.items():
            require(
                isinstance(spec, dict) and spec.get("planner") in planners,
                f"variants.{name}.planner",
                spec.get("planner") if isinstance(spec, dict) else spec,
                f"one of {', '.join(planners)}",
            )
            if "prediction" in spec:
                require(
                    spec["prediction"] in predictions,
                    f"variants.{name}.prediction",
                    spec["prediction"],
                    f"one of {', '.join(predictions)}",
                )
            for key in spec.get("scenario_keys", {}):
                known = [f.name for f in fields(ScenarioConfig)]
                require(
                    key in known,
                    f"variants.{name}.scenario_keys.{key}",
                    spec["scenario_keys"][key],
                    f"a scenario key: {', '.join(known)}",
                )
            for key in spec.get("prediction_keys", {}):
                known = [f.name for f in fields(PredictionConfig) if not f.name.startswith("_")]
                require(
                    key in known,
                    f"variants.{name}.prediction_keys.{key}",
                    spec["prediction_keys"][key],
                    f"a prediction key: {', '.join(known)}",
                )
        self.planners = list(dict.fromkeys(spec["planner"] for spec in self.variants.values()))
        super().__post_init__()
        require(
            len(self.reward_horizons_s) > 0 and all(h > 0 for h in self.reward_horizons_s),
            "reward_horizons_s",
            list(self.reward_horizons_s),
            "a non-empty list of horizons > 0 s",
        )
        for pair in self.comparisons:
            require(
                len(pair) == 2 and all(v in self.variants for v in pair) and pair[0] != pair[1],
                "comparisons",
                [list(p) for p in self.comparisons],
                f"[A, B] pairs of two different variants from {', '.join(self.variants)}",
            )
        compared = {tuple(pair) for pair in self.comparisons}
        for role, value in self.readings.items():
            pairs = reading_pairs(value)
            require(
                len(pairs) > 0
                and all(
                    (a, b) in compared
                    for a, b, _ in pairs
                    if not self.selected_variants or {a, b} <= set(self.variants)
                ),
                f"readings.{role}",
                value,
                "[A, B], [A, B, label] or a list of them, each [A, B] one of comparisons",
            )


PERTURBATION_KEYS = ("key", "sizes", "unit", "label", "set", "margin_at")


@dataclass
class StressMargin:
    """The planners whose safety threshold is raised to buy safety back, by how much, under each perturbation at
    its ``margin_at`` size (and unperturbed: what the margin costs without stress)."""

    planners: list[str] = field(default_factory=lambda: ["spap", "mpc"])
    margins_m: list[float] = field(
        default_factory=lambda: [1.0, 2.0, 4.0]
    )  # [m] above scenario.min_gap_m


@dataclass
class StressExperimentConfig(ExperimentConfig):
    """``python -m pipelines.stress``: every planner under each perturbation of ``stress``, at each of its sizes.

    ``perturbations`` maps a name to ``key`` (the ``stress`` key it sizes), ``sizes`` (ascending, from 0),
    ``unit``, ``label``, optionally ``set`` (other stress keys it fixes) and ``margin_at`` (the size the
    margins are measured at; default its largest)."""

    perturbations: dict[str, dict[str, Any]] = field(default_factory=dict)
    # run only these (empty: all)
    selected_perturbations: list[str] = field(default_factory=list)
    margin: StressMargin = field(default_factory=StressMargin)

    def __post_init__(self) -> None:
        stress_keys = [f.name for f in fields(StressConfig) if f.name != "name"]
        self.perturbations = selected_entries(
            self.perturbations, self.selected_perturbations, "selected_perturbations"
        )
        require(
            len(self.perturbations) > 0,
            "perturbations",
            dict(self.perturbations),
            "a non-empty mapping name -> {key: a stress key, sizes: [0, ...]}",
        )
        for name, spec in self.perturbations.items():
            where = f"perturbations.{name}"
            require(
                isinstance(spec, dict) and set(spec) <= set(PERTURBATION_KEYS),
                where,
                spec,
                f"a mapping of {', '.join(PERTURBATION_KEYS)}",
            )
            require(
                spec.get("key") in stress_keys,
                f"{where}.key",
                spec.get("key"),
                f"a stress key: {', '.join(stress_keys)}",
            )
            sizes = list(spec.get("sizes", []))
            require(
                len(sizes) >= 2
                and sizes[0] == 0
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in sizes)
                and all(a < b for a, b in zip(sizes, sizes[1:])),
                f"{where}.sizes",
                sizes,
                "an ascending list of two or more sizes starting at 0 (0: unperturbed)",
            )
            for key in spec.get("set", {}):
                require(
                    key in stress_keys and key != spec["key"],
                    f"{where}.set.{key}",
                    spec["set"][key],
                    f"another stress key: {', '.join(k for k in stress_keys if k != spec['key'])}",
                )
            if "margin_at" in spec:
                require(
                    spec["margin_at"] in sizes[1:],
                    f"{where}.margin_at",
                    spec["margin_at"],
                    f"one of its sizes above 0: {sizes[1:]}",
                )
        known = group_options("planner")
        for name in self.margin.planners:
            require(
                name in known,
                "margin.planners",
                list(self.margin.planners),
                f"names from {', '.join(known)}",
            )
        require(
            all(m > 0 for m in self.margin.margins_m)
            and all(a < b for a, b in zip(self.margin.margins_m, self.margin.margins_m[1:])),
            "margin.margins_m",
            list(self.margin.margins_m),
            "an ascending list of margins > 0 m (empty: no margin rows)",
        )
        super().__post_init__()


def reading_pairs(value: Any) -> list[tuple[str, str, str | None]]:
    """A reading's comparisons as (A, B, label or None); [] when ``value`` has neither form."""

    def one(item: Any) -> tuple[str, str, str | None] | None:
        if isinstance(item, (list, tuple)) and len(item) in (2, 3):
            if all(isinstance(x, str) for x in item):
                return (item[0], item[1], item[2] if len(item) == 3 else None)
        return None

    if one(value) is not None:
        return [one(value)]  # type: ignore[list-item]
    if isinstance(value, (list, tuple)):
        pairs = [one(item) for item in value]
        if pairs and all(p is not None for p in pairs):
            return pairs  # type: ignore[return-value]
    return []


@dataclass
class BenchConfig(RunSettings):
    """``python -m pipelines.bench``: decision and episode times, time against N_s, two workers against one,
    memory at scale. Every measurement sets its own episodes but the decision timings' (``episodes``)."""

    planner: dict[str, Any] = field(
        default_factory=dict
    )  # planner-key overrides, as an experiment's
    planners: list[str] = field(default_factory=list)  # the planners timed (conf/planner/NAME.yaml)
    episodes: int = 40  # [episodes] per planner, the decision timings in SUMO in this process
    n_jobs: int = 2  # [processes] workers of the memory-at-scale sweeps
    # code raising on an episode of the bench's sweeps: stop | carry_on (docs/failures.md)
    on_failure: OnFailure = OnFailure.stop
    # [-] interleaved slices of those episodes (a slow spell hits every planner alike)
    rounds: int = 4
    n_samples: int = 50  # [-] N_s of the SPAP rows (paper Table II's sweet spot)
    n_samples_values: list[int] = field(default_factory=lambda: [10, 25, 50, 100, 200])
    speedup_planner: str = "spap"
    speedup_episodes: int = 400  # [episodes] timed with n_jobs = 1 and with n_jobs = 2
    speedup_repeats: int = 3  # [-] alternated timings of each; the ratio of the medians
    # planner of the memory-at-scale sweeps (a cheap one: memory is the point)
    memory_planner: str = "idm1"
    # [episodes] sweep sizes compared
    memory_episodes: list[int] = field(default_factory=lambda: [10000, 100000])
    # SPAP's, timed
    reward_models: list[str] = field(default_factory=lambda: ["sampled", "adaptive", "recourse"])
    # [s] each timed at these
    reward_model_horizons_s: list[float] = field(default_factory=lambda: [1.0, 8.0])
    # timed again under scenario=uncertain_speed
    uncertain_speed_planners: list[str] = field(default_factory=list)
    # timed with K surrounding vehicles (scenario=traffic), each against IDM1 at the same K
    traffic_planners: list[str] = field(default_factory=list)
    traffic_vehicles: list[int] = field(default_factory=list)  # [-] the K timed

    def __post_init__(self) -> None:
        super().__post_init__()
        known = group_options("planner")
        for key in ("uncertain_speed_planners", "traffic_planners"):
            require(
                all(name in known for name in getattr(self, key)),
                key,
                list(getattr(self, key)),
                f"names from {', '.join(known)}",
            )
        require(
            all(isinstance(k, int) and 1 <= k <= MAX_VEHICLES for k in self.traffic_vehicles),
            "traffic_vehicles",
            list(self.traffic_vehicles),
            f"whole numbers of surrounding vehicles in 1..{MAX_VEHICLES}",
        )
        models = [m.value for m in RewardModel]
        require(
            all(m in models for m in self.reward_models),
            "reward_models",
            list(self.reward_models),
            f"names from {', '.join(models)}",
        )
        require(
            all(h > 0 for h in self.reward_model_horizons_s),
            "reward_model_horizons_s",
            list(self.reward_model_horizons_s),
            "horizons > 0 s",
        )
        check_planners(list(self.planners))
        require(self.episodes >= 1, "episodes", self.episodes, ">= 1")
        require(self.n_jobs >= 1, "n_jobs", self.n_jobs, "a positive number of worker processes")
        require(
            1 <= self.rounds <= self.episodes,
            "rounds",
            self.rounds,
            f"in [1, episodes] = [1, {self.episodes}]",
        )
        require(self.speedup_episodes >= 2, "speedup_episodes", self.speedup_episodes, ">= 2")
        require(self.speedup_repeats >= 1, "speedup_repeats", self.speedup_repeats, ">= 1")
        require(
            len(self.n_samples_values) >= 1 and all(n >= 1 for n in self.n_samples_values),
            "n_samples_values",
            list(self.n_samples_values),
            "a non-empty list of integers >= 1",
        )
        require(
            len(self.memory_episodes) >= 1 and all(n >= 1 for n in self.memory_episodes),
            "memory_episodes",
            list(self.memory_episodes),
            "a non-empty list of integers >= 1",
        )


@dataclass
class ReplayConfig:
    """Top-level config of ``python -m pipelines.replay``."""

    run: str = MISSING  # a finished run directory (its .hydra/config.yaml and episodes.parquet)
    episode: int = MISSING  # episode id K
    planner: Any = None  # planner=NAME selects conf/planner/NAME.yaml; only its name is used
    # a paired replay: these planners' runs in ``run``, one timeline
    planners: list[str] = field(default_factory=list)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)

    def __post_init__(self) -> None:
        known = group_options("planner")
        for name in self.planners:
            require(
                name in known, "planners", list(self.planners), f"names from {', '.join(known)}"
            )
