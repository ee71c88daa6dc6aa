"""Typed schemas for every Hydra config group.

Each YAML file of a group starts with ``defaults: [<schema name>]`` so that
Hydra validates it against the dataclass here at composition time; range and
cross-field checks live in ``__post_init__`` and run when the pipeline calls
``OmegaConf.to_object``. Every field states its unit; fields the paper does not
fix carry ``# ours`` and are listed in docs/parameters.md.

The schemas are plain (not frozen) dataclasses because Hydra must merge
command-line overrides into them; runtime data (episode specs, states) are
frozen dataclasses elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Dict, List, Optional

from spap.errors import ConfigError


def _require(condition: bool, key: str, value: object, allowed: str) -> None:
    """Raise a ConfigError naming the key, the value and what is allowed."""
    if not condition:
        raise ConfigError(key, value, allowed)


def require_all(checks: list[tuple[str, object, bool, str]]) -> None:
    """``_require`` for each (key, value, condition, allowed), in order."""
    for key, value, condition, allowed in checks:
        _require(condition, key, value, allowed)


def _check_range(key: str, lo: float, hi: float) -> None:
    _require(lo <= hi, key, [lo, hi], "a [low, high] pair with low <= high")


# --------------------------------------------------------------------------- scenario
@dataclass
class ScenarioConfig:
    """The highway scenario: paper facts plus our calibrated choices."""

    # Paper facts.
    episode_s: float = 12.0  # [s] episode length (paper Sec. IV)
    step_s: float = 0.1  # [s] simulation and control step (paper Sec. IV)
    speed_limit_mps: float = 30.0  # [m/s] highway speed limit (paper Sec. IV)
    desired_speed: float = 25.0  # [m/s] S's desired speed v_d, also IDM's (paper Sec. IV)
    route_probs: Optional[List[float]] = None  # (p1, p2, p3); null = sampled per episode
    # Ours (see docs/parameters.md for the reason of each).
    route_prob_concentration: float = 1.0  # [-] Dirichlet alpha of the per-episode sampler
    min_gap_m: float = 10.0  # [m] d_m, front-to-front gap in the same lane
    vehicle_length_m: float = 5.0  # [m] both vehicles
    ego_accel_min_mps2: float = -6.0  # [m/s^2] a_min
    ego_accel_max_mps2: float = 2.5  # [m/s^2] a_max
    ego_start_m: float = 100.0  # [m] ego position at t=0 along the road
    ego_speed0_mps: List[float] = field(default_factory=lambda: [24.0, 26.0])  # [m/s] U[lo, hi]
    s_gap0_m: List[float] = field(default_factory=lambda: [20.0, 70.0])  # [m] S ahead of E, U[lo, hi]
    s_speed0_mps: List[float] = field(default_factory=lambda: [15.0, 25.0])  # [m/s] U[lo, hi]
    s_speed_gain_per_s: float = 0.5  # [1/s] S's speed controller a = k (v_d - v)
    s_accel_min_mps2: float = -3.0  # [m/s^2] S's acceleration bounds
    s_accel_max_mps2: float = 2.0  # [m/s^2]
    lc0_offset_m: float = 0.0  # [m] d_lc^0 - d_S(0): S indicates from its start
    lc_aggr_coeff_m: float = -15.0  # [m] d_a (< 0, paper Eq. 8)
    lc_const_m: float = 50.0  # [m] d_c (paper Eq. 8)
    lc_noise_halfwidth_m: float = 10.0  # [m] d_n ~ U[-w, w]

    def __post_init__(self) -> None:
        _require(self.episode_s > 0, "scenario.episode_s", self.episode_s, "a positive duration in s")
        _require(self.step_s > 0, "scenario.step_s", self.step_s, "a positive step in s")
        steps = self.episode_s / self.step_s
        _require(abs(steps - round(steps)) < 1e-9, "scenario.episode_s", self.episode_s,
                 f"a whole number of steps of {self.step_s} s")
        _require(self.speed_limit_mps > 0, "scenario.speed_limit_mps", self.speed_limit_mps, "> 0")
        _require(0 < self.desired_speed <= self.speed_limit_mps, "scenario.desired_speed",
                 self.desired_speed, f"a speed in (0, speed_limit_mps={self.speed_limit_mps}] m/s")
        if self.route_probs is not None:
            probs = list(self.route_probs)
            _require(len(probs) == 3, "scenario.route_probs", probs, "a list of 3 probabilities (p1, p2, p3) or null")
            _require(all(p >= 0 and math.isfinite(p) for p in probs), "scenario.route_probs", probs,
                     "non-negative probabilities")
            _require(abs(sum(probs) - 1.0) < 1e-6, "scenario.route_probs", probs, "probabilities that sum to 1")
        _require(self.route_prob_concentration > 0, "scenario.route_prob_concentration",
                 self.route_prob_concentration, "> 0")
        _require(self.min_gap_m > self.vehicle_length_m, "scenario.min_gap_m", self.min_gap_m,
                 f"> vehicle_length_m={self.vehicle_length_m} (a SUMO collision must count as unsafe)")
        _require(self.vehicle_length_m > 0, "scenario.vehicle_length_m", self.vehicle_length_m, "> 0")
        _require(self.ego_accel_min_mps2 < 0 < self.ego_accel_max_mps2, "scenario.ego_accel_min_mps2",
                 [self.ego_accel_min_mps2, self.ego_accel_max_mps2], "a_min < 0 < a_max")
        for key in ("ego_speed0_mps", "s_gap0_m", "s_speed0_mps"):
            pair = getattr(self, key)
            _require(len(pair) == 2, f"scenario.{key}", pair, "a [low, high] pair")
            _check_range(f"scenario.{key}", *pair)
        _require(0 <= self.ego_speed0_mps[0] and self.ego_speed0_mps[1] <= self.speed_limit_mps,
                 "scenario.ego_speed0_mps", self.ego_speed0_mps, f"speeds in [0, {self.speed_limit_mps}] m/s")
        _require(0 <= self.s_speed0_mps[0] and self.s_speed0_mps[1] <= self.speed_limit_mps,
                 "scenario.s_speed0_mps", self.s_speed0_mps, f"speeds in [0, {self.speed_limit_mps}] m/s")
        _require(self.s_gap0_m[0] >= self.vehicle_length_m, "scenario.s_gap0_m", self.s_gap0_m,
                 f"gaps >= vehicle_length_m={self.vehicle_length_m} (no overlap at insertion)")
        _require(self.s_speed_gain_per_s > 0, "scenario.s_speed_gain_per_s", self.s_speed_gain_per_s, "> 0")
        _require(self.s_accel_min_mps2 < 0 < self.s_accel_max_mps2, "scenario.s_accel_min_mps2",
                 [self.s_accel_min_mps2, self.s_accel_max_mps2], "min < 0 < max")
        _require(self.lc_aggr_coeff_m < 0, "scenario.lc_aggr_coeff_m", self.lc_aggr_coeff_m, "d_a < 0 (paper)")
        _require(self.lc_noise_halfwidth_m >= 0, "scenario.lc_noise_halfwidth_m", self.lc_noise_halfwidth_m, ">= 0")
        _require(self.lc0_offset_m >= 0, "scenario.lc0_offset_m", self.lc0_offset_m, ">= 0")
        _require(self.lc_gap_min_m > self.speed_limit_mps * self.step_s, "scenario.lc_const_m", self.lc_const_m,
                 "d_c + d_a - noise larger than one step of travel (one lane change per step)")
        from spap.sim.network import diverge_position_m, road_length_m

        last_change_m = self.ego_start_m + self.s_gap0_m[1] + self.lc0_offset_m + 2 * self.lc_gap_max_m
        _require(last_change_m + self.speed_limit_mps * self.step_s < diverge_position_m(), "scenario.s_gap0_m",
                 self.s_gap0_m, f"starts and lane-change gaps that put route-3 S in lane 2 before the ramp at "
                 f"{diverge_position_m():.0f} m (latest change now at {last_change_m:.0f} m)")
        reach_m = max(self.ego_start_m, self.ego_start_m + self.s_gap0_m[1]) + self.speed_limit_mps * self.episode_s
        _require(reach_m < road_length_m(), "scenario.episode_s", self.episode_s,
                 f"an episode short enough to stay on the {road_length_m():.0f} m road")

    @property
    def n_steps(self) -> int:
        """Control steps per episode."""
        return int(round(self.episode_s / self.step_s))

    @property
    def lc_gap_min_m(self) -> float:
        """[m] smallest possible lane-change gap d_a*1 + d_c - w."""
        return self.lc_aggr_coeff_m + self.lc_const_m - self.lc_noise_halfwidth_m

    @property
    def lc_gap_max_m(self) -> float:
        """[m] largest possible lane-change gap d_a*(-1) + d_c + w."""
        return -self.lc_aggr_coeff_m + self.lc_const_m + self.lc_noise_halfwidth_m


# --------------------------------------------------------------------- aggressiveness
@dataclass
class AggressivenessConfig:
    """Population of S drivers; "+agg" planners are told each driver's q_a."""

    name: str = "uniform"
    q_min: float = -1.0  # [-] q_a ~ U[q_min, q_max]
    q_max: float = 1.0  # [-]

    def __post_init__(self) -> None:
        _require(-1.0 <= self.q_min <= self.q_max <= 1.0, "aggressiveness.q_min",
                 [self.q_min, self.q_max], "-1 <= q_min <= q_max <= 1 (paper Eq. 8)")


# ------------------------------------------------------------------------- prediction
class PredictionKind(str, Enum):
    oracle = "oracle"
    uniform = "uniform"
    noisy = "noisy"
    overconfident = "overconfident"


@dataclass
class PredictionConfig:
    """How route probabilities and parameter supports given to planners relate to the truth."""

    name: PredictionKind = PredictionKind.oracle
    prob_noise_sigma: float = 0.0  # [-] log-normal perturbation of p_i (noisy only)
    support_scale: float = 1.0  # [-] lane-change gap support scaled about its centre (< 1: overconfident)

    def __post_init__(self) -> None:
        _require(self.prob_noise_sigma >= 0, "prediction.prob_noise_sigma", self.prob_noise_sigma, ">= 0")
        _require(0 <= self.support_scale <= 1, "prediction.support_scale", self.support_scale, "in [0, 1]")


# --------------------------------------------------------------------------- planners
class LeaderRule(str, Enum):
    """Which S the IDM baselines follow (DESIGN 2, our reading of the paper)."""

    same_lane = "same_lane"  # IDM1: S in the ego's lane
    adjacent_indicating = "adjacent_indicating"  # IDM2: also S in lane 1 indicating right
    any_lane = "any_lane"  # IDM3: S ahead in any highway lane


@dataclass
class PlannerConfig:
    """Fields shared by every planner."""

    _target_: str = "???"
    name: str = "???"  # config name, e.g. idm1
    display_name: str = "???"  # name in tables, e.g. IDM1


@dataclass
class IdmPlannerConfig(PlannerConfig):
    """Intelligent Driver Model baseline (Treiber et al.)."""

    leader_rule: LeaderRule = LeaderRule.same_lane
    desired_speed_mps: float = 25.0  # [m/s] v_0, = scenario.desired_speed (paper: IDM rows stay below 25)
    time_headway_s: float = 1.2  # [s] T, ours
    standstill_gap_m: float = 4.0  # [m] s_0 bumper-to-bumper, ours
    max_accel_mps2: float = 1.5  # [m/s^2] a, ours
    comfortable_decel_mps2: float = 2.0  # [m/s^2] b, ours
    accel_exponent: float = 4.0  # [-] delta, the usual IDM value

    def __post_init__(self) -> None:
        _require(self.desired_speed_mps > 0, "planner.desired_speed_mps", self.desired_speed_mps, "> 0")
        _require(self.time_headway_s >= 0, "planner.time_headway_s", self.time_headway_s, ">= 0")
        _require(self.standstill_gap_m >= 0, "planner.standstill_gap_m", self.standstill_gap_m, ">= 0")
        _require(self.max_accel_mps2 > 0, "planner.max_accel_mps2", self.max_accel_mps2, "> 0")
        _require(self.comfortable_decel_mps2 > 0, "planner.comfortable_decel_mps2",
                 self.comfortable_decel_mps2, "> 0")
        _require(self.accel_exponent > 0, "planner.accel_exponent", self.accel_exponent, "> 0")


# ---------------------------------------------------------------------------- backend
class BackendKind(str, Enum):
    loky = "loky"
    dask = "dask"


@dataclass
class BackendConfig:
    """Where episodes run: joblib's loky worker processes, or a dask.distributed cluster."""

    name: BackendKind = BackendKind.loky
    chunk_episodes: int = 25  # [episodes] per task; ours: amortises task overhead, keeps the bar moving
    address: Optional[str] = None  # dask only: tcp://HOST:PORT of a running scheduler; null = a LocalCluster

    def __post_init__(self) -> None:
        _require(self.chunk_episodes >= 1, "backend.chunk_episodes", self.chunk_episodes, ">= 1")
        if self.address is not None:
            _require(BackendKind(self.name) is BackendKind.dask, "backend.address", self.address,
                     "no address with backend=loky (use backend=dask)")
            _require(str(self.address).startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")),
                     "backend.address", self.address, "a scheduler address such as tcp://HOST:8786")


# ------------------------------------------------------------------------------ sweep
RECORD_MODES = ("unsafe", "none", "all")


@dataclass
class SweepConfig:
    """Top-level config of ``python -m pipelines.sweep``."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    aggressiveness: AggressivenessConfig = field(default_factory=AggressivenessConfig)
    backend: BackendConfig = field(default_factory=BackendConfig)
    episodes: int = 1000  # [episodes] ids 0 .. episodes-1
    seed: int = 0  # [-] root seed; episode K uses SeedSequence([seed, K])
    n_jobs: int = 2  # [processes]
    progress: bool = True  # show a progress bar on stderr
    record: Any = "unsafe"  # rerun recordings: unsafe | none | all | [ids]
    record_cap: int = 20  # [files] at most this many recordings for record=unsafe
    resume: bool = False  # finish an interrupted sweep in the same hydra.run.dir

    def __post_init__(self) -> None:
        _require(self.episodes > 0, "episodes", self.episodes, "a positive number of episodes")
        _require(self.seed >= 0, "seed", self.seed, "a non-negative integer")
        _require(self.n_jobs >= 1, "n_jobs", self.n_jobs, "a positive number of worker processes")
        _require(self.record_cap >= 0, "record_cap", self.record_cap, ">= 0")
        if isinstance(self.record, (list, tuple)):
            ids = list(self.record)
            _require(all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < self.episodes for i in ids),
                     "record", ids, f"episode ids in [0, {self.episodes - 1}]")
            self.record = ids
        else:
            _require(self.record in RECORD_MODES, "record", self.record,
                     f"one of {', '.join(RECORD_MODES)} or a list of episode ids")


# ------------------------------------------------------------------------------ experiments
PLANNER_NAMES = ("idm1", "idm2", "idm3", "mpc", "mpc_agg", "spap", "spap_agg")


@dataclass
class ExperimentConfig:
    """Settings shared by Table I, Fig. 2 and Table II: every row is a sweep with these groups.

    ``planner`` holds planner-key overrides (``planner.n_samples=100``) applied to every row whose
    planner has that key.
    """

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    aggressiveness: AggressivenessConfig = field(default_factory=AggressivenessConfig)
    backend: BackendConfig = field(default_factory=BackendConfig)
    planner: Dict[str, Any] = field(default_factory=dict)
    planners: List[str] = field(default_factory=lambda: list(PLANNER_NAMES))
    episodes: int = 10000  # [episodes] per row
    seed: int = 0
    n_jobs: int = 2
    progress: bool = True
    record: Any = "unsafe"
    record_cap: int = 20
    resume: bool = False

    def __post_init__(self) -> None:
        _require(self.episodes > 0, "episodes", self.episodes, "a positive number of episodes")
        _require(self.seed >= 0, "seed", self.seed, "a non-negative integer")
        _require(self.n_jobs >= 1, "n_jobs", self.n_jobs, "a positive number of worker processes")
        _require(len(self.planners) > 0, "planners", list(self.planners), f"a non-empty list of {', '.join(PLANNER_NAMES)}")
        for name in self.planners:
            _require(name in PLANNER_NAMES, "planners", list(self.planners), f"names from {', '.join(PLANNER_NAMES)}")
        _require(len(set(self.planners)) == len(self.planners), "planners", list(self.planners), "no repeated names")


@dataclass
class Table1Config(ExperimentConfig):
    """``python -m pipelines.table1``: every planner on the same episodes."""


@dataclass
class FigureP1Config(ExperimentConfig):
    """``python -m pipelines.figure_p1``: p = (p1, 1 - p3 - p1, p3) for each p1."""

    p1_values: List[float] = field(default_factory=lambda: [round(0.1 * k, 10) for k in range(9)])
    p3: float = 0.2  # [-] paper Fig. 2

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(0.0 <= self.p3 <= 1.0, "p3", self.p3, "a probability in [0, 1]")
        _require(len(self.p1_values) >= 1, "p1_values", list(self.p1_values), "a non-empty list")
        for p1 in self.p1_values:
            _require(0.0 <= p1 <= 1.0 - self.p3 + 1e-9, "p1_values", list(self.p1_values),
                     f"values in [0, 1 - p3] = [0, {1.0 - self.p3:g}]")


@dataclass
class Table2Config(ExperimentConfig):
    """``python -m pipelines.table2``: SPAP for each N_s at fixed route probabilities."""

    n_samples_values: List[int] = field(default_factory=lambda: [10, 25, 50, 100, 200])
    timing_episodes: int = 40  # [episodes] per N_s, timed in one process after the sweeps
    timing_rounds: int = 4  # [-] interleaved slices of those episodes
    sampling_check_episodes: int = 100  # [episodes] of the sampling check after the sweeps (0: none)
    sampling_check_reference: int = 1000  # [-] samples per action of the check's reference SPAP
    sampling_check_resamples: int = 20  # [-] subsets of N_s samples per decision and N_s

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(len(self.n_samples_values) >= 1 and all(n >= 1 for n in self.n_samples_values),
                 "n_samples_values", list(self.n_samples_values), "a non-empty list of integers >= 1")
        _require(self.timing_episodes >= 1, "timing_episodes", self.timing_episodes, ">= 1")
        _require(1 <= self.timing_rounds <= self.timing_episodes, "timing_rounds", self.timing_rounds,
                 f"in [1, timing_episodes] = [1, {self.timing_episodes}]")
        _require(self.sampling_check_episodes >= 0, "sampling_check_episodes", self.sampling_check_episodes,
                 ">= 0 (0 skips the check)")
        largest = max(self.n_samples_values)
        _require(self.sampling_check_reference >= largest, "sampling_check_reference", self.sampling_check_reference,
                 f">= the largest N_s ({largest})")
        _require(self.sampling_check_resamples >= 1, "sampling_check_resamples", self.sampling_check_resamples, ">= 1")
