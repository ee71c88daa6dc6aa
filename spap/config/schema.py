"""Typed schemas of the scenario, prediction, aggressiveness and backend config groups.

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
from pathlib import Path

from spap.config.checks import require, require_range
from spap.config.defaults import DEFAULT_TRACKING_URI
from spap.network import diverge_position_m, road_length_m

# --------------------------------------------------------------------------- scenario
MAX_VEHICLES = (
    8  # [-] ours: the most surrounding vehicles a scenario holds (the bench measures up to 4)
)


@dataclass
class ScenarioConfig:
    """The highway scenario: paper facts plus our calibrated choices."""

    # Paper facts.
    episode_s: float = 12.0  # [s] episode length (paper Sec. IV)
    step_s: float = 0.1  # [s] simulation and control step (paper Sec. IV)
    speed_limit_mps: float = 30.0  # [m/s] highway speed limit (paper Sec. IV)
    desired_speed: float = 25.0  # [m/s] S's desired speed v_d, also IDM's (paper Sec. IV)
    route_probs: list[float] | None = None  # (p1, p2, p3); null = sampled per episode
    # Ours (see docs/parameters.md for the reason of each).
    route_prob_concentration: float = 1.0  # [-] Dirichlet alpha of the per-episode sampler
    min_gap_m: float = 10.0  # [m] d_m, front-to-front gap in the same lane
    vehicle_length_m: float = 5.0  # [m] both vehicles
    ego_accel_min_mps2: float = -6.0  # [m/s^2] a_min
    ego_accel_max_mps2: float = 2.5  # [m/s^2] a_max
    ego_start_m: float = 100.0  # [m] ego position at t=0 along the road
    ego_speed0_mps: list[float] = field(default_factory=lambda: [24.0, 26.0])  # [m/s] U[lo, hi]
    # [m] S ahead of E, U[lo, hi]
    s_gap0_m: list[float] = field(default_factory=lambda: [20.0, 70.0])
    s_speed0_mps: list[float] = field(default_factory=lambda: [15.0, 25.0])  # [m/s] U[lo, hi]
    s_speed_gain_per_s: float = 0.5  # [1/s] S's speed controller a = k (v_d - v)
    s_accel_min_mps2: float = -3.0  # [m/s^2] S's acceleration bounds
    s_accel_max_mps2: float = 2.0  # [m/s^2]
    # [1/s] [low, high]: S's gain drawn per episode; null: fixed
    s_speed_gain_box_per_s: list[float] | None = None
    # [m/s^2] [low, high]: S's a_max drawn per episode; null: fixed
    s_accel_max_box_mps2: list[float] | None = None
    lc0_offset_m: float = 0.0  # [m] d_lc^0 - d_S(0): S indicates from its start
    lc_aggr_coeff_m: float = -15.0  # [m] d_a (< 0, paper Eq. 8)
    lc_const_m: float = 50.0  # [m] d_c (paper Eq. 8)
    lc_noise_halfwidth_m: float = 10.0  # [m] d_n ~ U[-w, w]
    # Traffic (ours, docs/traffic.md): K surrounding vehicles of S's kind; K = 1 is the paper's scenario.
    vehicles: int = 1  # [-] K, the surrounding vehicles (S is vehicle 1)
    # [m] vehicles 2..K start ahead of the ego in lane 0, U[lo, hi]
    traffic_gap0_m: list[float] = field(default_factory=lambda: [20.0, 120.0])
    traffic_clearance_m: float = 2.0  # [m] beyond d_m, between surrounding vehicles' modelled paths
    traffic_draws_max: int = (
        1000  # [-] tries at a start that keeps a vehicle clear of the earlier ones
    )

    def __post_init__(self) -> None:
        require(
            self.episode_s > 0, "scenario.episode_s", self.episode_s, "a positive duration in s"
        )
        require(self.step_s > 0, "scenario.step_s", self.step_s, "a positive step in s")
        steps = self.episode_s / self.step_s
        require(
            abs(steps - round(steps)) < 1e-9,
            "scenario.episode_s",
            self.episode_s,
            f"a whole number of steps of {self.step_s} s",
        )
        require(self.speed_limit_mps > 0, "scenario.speed_limit_mps", self.speed_limit_mps, "> 0")
        require(
            0 < self.desired_speed <= self.speed_limit_mps,
            "scenario.desired_speed",
            self.desired_speed,
            f"a speed in (0, speed_limit_mps={self.speed_limit_mps}] m/s",
        )
        if self.route_probs is not None:
            probs = list(self.route_probs)
            require(
                len(probs) == 3,
                "scenario.route_probs",
                probs,
                "a list of 3 probabilities (p1, p2, p3) or null",
            )
            require(
                all(p >= 0 and math.isfinite(p) for p in probs),
                "scenario.route_probs",
                probs,
                "non-negative probabilities",
            )
            require(
                abs(sum(probs) - 1.0) < 1e-6,
                "scenario.route_probs",
                probs,
                "probabilities that sum to 1",
            )
        require(
            self.route_prob_concentration > 0,
            "scenario.route_prob_concentration",
            self.route_prob_concentration,
            "> 0",
        )
        require(
            self.min_gap_m > self.vehicle_length_m,
            "scenario.min_gap_m",
            self.min_gap_m,
            f"> vehicle_length_m={self.vehicle_length_m} (a SUMO collision must count as unsafe)",
        )
        require(
            self.vehicle_length_m > 0, "scenario.vehicle_length_m", self.vehicle_length_m, "> 0"
        )
        require(
            self.ego_accel_min_mps2 < 0 < self.ego_accel_max_mps2,
            "scenario.ego_accel_min_mps2",
            [self.ego_accel_min_mps2, self.ego_accel_max_mps2],
            "a_min < 0 < a_max",
        )
        for key in ("ego_speed0_mps", "s_gap0_m", "s_speed0_mps", "traffic_gap0_m"):
            pair = getattr(self, key)
            require(len(pair) == 2, f"scenario.{key}", pair, "a [low, high] pair")
            require_range(f"scenario.{key}", *pair)
        require(
            0 <= self.ego_speed0_mps[0] and self.ego_speed0_mps[1] <= self.speed_limit_mps,
            "scenario.ego_speed0_mps",
            self.ego_speed0_mps,
            f"speeds in [0, {self.speed_limit_mps}] m/s",
        )
        require(
            0 <= self.s_speed0_mps[0] and self.s_speed0_mps[1] <= self.speed_limit_mps,
            "scenario.s_speed0_mps",
            self.s_speed0_mps,
            f"speeds in [0, {self.speed_limit_mps}] m/s",
        )
        require(
            self.s_gap0_m[0] >= self.vehicle_length_m,
            "scenario.s_gap0_m",
            self.s_gap0_m,
            f"gaps >= vehicle_length_m={self.vehicle_length_m} (no overlap at insertion)",
        )
        require(
            self.s_speed_gain_per_s > 0,
            "scenario.s_speed_gain_per_s",
            self.s_speed_gain_per_s,
            "> 0",
        )
        require(
            self.s_accel_min_mps2 < 0 < self.s_accel_max_mps2,
            "scenario.s_accel_min_mps2",
            [self.s_accel_min_mps2, self.s_accel_max_mps2],
            "min < 0 < max",
        )
        self._check_speed_box()
        self._check_traffic()
        require(
            self.lc_aggr_coeff_m < 0,
            "scenario.lc_aggr_coeff_m",
            self.lc_aggr_coeff_m,
            "d_a < 0 (paper)",
        )
        require(
            self.lc_noise_halfwidth_m >= 0,
            "scenario.lc_noise_halfwidth_m",
            self.lc_noise_halfwidth_m,
            ">= 0",
        )
        require(self.lc0_offset_m >= 0, "scenario.lc0_offset_m", self.lc0_offset_m, ">= 0")
        require(
            self.lc_gap_min_m > self.step_travel_m,
            "scenario.lc_const_m",
            self.lc_const_m,
            "d_c + d_a - noise larger than one step of travel (one lane change per step)",
        )
        last_change_m = self.latest_lane_change_m()
        require(
            self.changes_before_ramp(last_change_m),
            "scenario.s_gap0_m",
            self.s_gap0_m,
            f"starts and lane-change gaps that put route-3 S in lane 2 before the ramp at "
            f"{diverge_position_m():.0f} m (latest change now at {last_change_m:.0f} m)",
        )
        reach_m = (
            max(self.ego_start_m, self.ego_start_m + self.farthest_gap0_m)
            + self.speed_limit_mps * self.episode_s
        )
        require(
            reach_m < road_length_m(),
            "scenario.episode_s",
            self.episode_s,
            f"an episode short enough to stay on the {road_length_m():.0f} m road",
        )

    def _check_traffic(self) -> None:
        """K surrounding vehicles: a count the recordings and columns can hold, starts ahead of the ego that leave
        room for the vehicle length, and a clearance and a number of tries that can place them."""
        require(
            isinstance(self.vehicles, int) and 1 <= self.vehicles <= MAX_VEHICLES,
            "scenario.vehicles",
            self.vehicles,
            f"a whole number of surrounding vehicles in 1..{MAX_VEHICLES}",
        )
        require(
            self.traffic_gap0_m[0] >= self.vehicle_length_m,
            "scenario.traffic_gap0_m",
            self.traffic_gap0_m,
            f"gaps >= vehicle_length_m={self.vehicle_length_m} (no overlap with the ego at insertion)",
        )
        require(
            self.traffic_clearance_m >= 0,
            "scenario.traffic_clearance_m",
            self.traffic_clearance_m,
            ">= 0 m",
        )
        require(
            self.traffic_draws_max >= 1,
            "scenario.traffic_draws_max",
            self.traffic_draws_max,
            "a whole number of tries >= 1",
        )

    @property
    def farthest_gap0_m(self) -> float:
        """[m] the farthest ahead of the ego any surrounding vehicle starts."""
        if self.vehicles > 1:
            return max(self.s_gap0_m[1], self.traffic_gap0_m[1])
        return self.s_gap0_m[1]

    def _check_speed_box(self) -> None:
        """S's uncertain longitudinal parameters: boxes in which its dynamics are monotone, so the box's corners
        bound its positions and speeds (``spap.prediction.speed_box``)."""
        gain_box, accel_box = self.s_speed_gain_box_per_s, self.s_accel_max_box_mps2
        for key, pair in (
            ("s_speed_gain_box_per_s", gain_box),
            ("s_accel_max_box_mps2", accel_box),
        ):
            if pair is None:
                continue
            require(len(pair) == 2, f"scenario.{key}", list(pair), "a [low, high] pair or null")
            require_range(f"scenario.{key}", *pair)
        if gain_box is not None:
            require(
                gain_box[0] > 0, "scenario.s_speed_gain_box_per_s", list(gain_box), "gains > 0 1/s"
            )
        key, value = (
            ("s_speed_gain_box_per_s", list(gain_box))
            if gain_box is not None
            else ("s_speed_gain_per_s", self.s_speed_gain_per_s)
        )
        require(
            self.s_speed_gain_range_per_s[1] * self.step_s <= 1.0,
            f"scenario.{key}",
            value,
            f"gains of at most 1 / step_s = {1.0 / self.step_s:g} 1/s (S's speed then never overshoots v_d, and "
            "its motion is monotone in its parameters: the box's corners bound it)",
        )
        if accel_box is not None:
            require(
                accel_box[0] > 0,
                "scenario.s_accel_max_box_mps2",
                list(accel_box),
                "maximum accelerations > 0 m/s^2 (S must be able to speed up to v_d)",
            )

    @property
    def s_speed_gain_range_per_s(self) -> tuple[float, float]:
        """[1/s] (low, high) of S's speed gain: its box, or the fixed gain twice."""
        box = self.s_speed_gain_box_per_s
        return (float(box[0]), float(box[1])) if box is not None else (self.s_speed_gain_per_s,) * 2

    @property
    def s_accel_max_range_mps2(self) -> tuple[float, float]:
        """[m/s^2] (low, high) of S's maximum acceleration: its box, or the fixed value twice."""
        box = self.s_accel_max_box_mps2
        return (float(box[0]), float(box[1])) if box is not None else (self.s_accel_max_mps2,) * 2

    @property
    def s_speed_uncertain(self) -> bool:
        """Whether S's speed gain or maximum acceleration is drawn per episode (``scenario=uncertain_speed``)."""
        boxes = (self.s_speed_gain_box_per_s, self.s_accel_max_box_mps2)
        return any(box is not None and box[0] < box[1] for box in boxes)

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

    @property
    def step_travel_m(self) -> float:
        """[m] the farthest a vehicle moves in one step (at the speed limit)."""
        return self.speed_limit_mps * self.step_s

    def changes_before_ramp(self, change_point_m: float) -> bool:
        """Whether a lane change into lane 2 at ``change_point_m`` is done before the ramp: it is commanded at the
        first step at or past the point (less than a step of travel past it) and shows after the next step's
        move (SUMO moves, then changes lanes), so the vehicle must still be on the approach edge then."""
        return change_point_m + 2 * self.step_travel_m <= diverge_position_m()

    def latest_lane_change_m(self, widening_m: float = 0.0) -> float:
        """[m] where S's second lane change is at the latest: its farthest start, then two of the longest
        gaps (each ``widening_m`` longer than Eq. 8 allows)."""
        return (
            self.ego_start_m
            + self.s_gap0_m[1]
            + self.lc0_offset_m
            + 2 * (self.lc_gap_max_m + widening_m)
        )


# --------------------------------------------------------------------- aggressiveness
@dataclass
class AggressivenessConfig:
    """Population of S drivers; "+agg" planners are told each driver's q_a."""

    name: str = "uniform"
    q_min: float = -1.0  # [-] q_a ~ U[q_min, q_max]
    q_max: float = 1.0  # [-]

    def __post_init__(self) -> None:
        require(
            -1.0 <= self.q_min <= self.q_max <= 1.0,
            "aggressiveness.q_min",
            [self.q_min, self.q_max],
            "-1 <= q_min <= q_max <= 1 (paper Eq. 8)",
        )


# ----------------------------------------------------------------------------- stress
def stress_changes(values: dict[str, object]) -> dict[str, object]:
    """The keys of a stress group's ``values`` (a StressConfig's or a saved run's) that differ from the
    unperturbed defaults, its name aside: empty, the run is unperturbed."""
    defaults = vars(StressConfig())
    return {k: v for k, v in values.items() if k != "name" and v != defaults.get(k)}


class NoiseLaw(str, Enum):
    """The law of the noise on S's observed position and speed (``stress.observation_noise``)."""

    uniform = "uniform"  # U[-b, b]: bounded by the key's value
    gaussian = "gaussian"  # N(0, sigma^2): the key's value is sigma


@dataclass
class StressConfig:
    """Perturbations of what Theorem 3.1 assumes (ours, docs/stress.md); every one off by default, so a run
    without them is the unperturbed run bit for bit."""

    name: str = "none"
    # law of the noise on S's observed position and speed
    observation_noise: NoiseLaw = NoiseLaw.uniform
    # [m] its bound (uniform) or standard deviation (gaussian) on d_S
    s_position_noise_m: float = 0.0
    s_speed_noise_mps: float = 0.0  # [m/s] the same on v_S
    # [steps] the ego applies the acceleration planned this many steps before
    actuation_delay_steps: int = 0
    # [s] time constant of a first-order lag of the applied acceleration
    actuation_lag_s: float = 0.0
    # [m/s^2] the ego's actual a_min lies this far above the assumed one
    braking_shortfall_mps2: float = 0.0
    # [m] S's lane-change noise half-width beyond the prediction's bound
    lc_noise_excess_m: float = 0.0
    q_a_excess: float = 0.0  # [-] S's q_a drawn from [q_min - e, q_max + e] (beyond [-1, 1])
    # [m/s^2] S brakes this hard once in each episode, against its speed law
    s_brake_mps2: float = 0.0
    s_brake_duration_s: float = 2.0  # [s] for this long, starting at a time drawn per episode

    def __post_init__(self) -> None:
        for key in (
            "s_position_noise_m",
            "s_speed_noise_mps",
            "actuation_lag_s",
            "braking_shortfall_mps2",
            "lc_noise_excess_m",
            "q_a_excess",
            "s_brake_mps2",
        ):
            value = getattr(self, key)
            require(
                math.isfinite(value) and value >= 0,
                f"stress.{key}",
                value,
                "a number >= 0 (0: off)",
            )
        require(
            self.actuation_delay_steps >= 0,
            "stress.actuation_delay_steps",
            self.actuation_delay_steps,
            "a whole number of control steps >= 0 (0: off)",
        )
        require(
            self.s_brake_duration_s > 0,
            "stress.s_brake_duration_s",
            self.s_brake_duration_s,
            "a positive duration in s",
        )

    @property
    def observes_noise(self) -> bool:
        """Whether S's observed state differs from the truth."""
        return self.s_position_noise_m > 0 or self.s_speed_noise_mps > 0

    @property
    def bends_actuation(self) -> bool:
        """Whether the applied acceleration may differ from the planned one (beyond the speed bounds)."""
        return (
            self.actuation_delay_steps > 0
            or self.actuation_lag_s > 0
            or self.braking_shortfall_mps2 > 0
        )

    @property
    def active(self) -> bool:
        """Whether any perturbation is on."""
        return (
            self.observes_noise
            or self.bends_actuation
            or self.lc_noise_excess_m > 0
            or self.q_a_excess > 0
            or self.s_brake_mps2 > 0
        )

    def check_with(self, scenario: ScenarioConfig) -> None:
        """The cross-group limits: perturbations of S alone (one surrounding vehicle), a braking shortfall that
        leaves the ego some braking, S's wider lane-change gaps still longer than a step of travel, and S's
        brake shorter than an episode."""
        changed = stress_changes(vars(self))
        require(
            scenario.vehicles == 1 or not changed,
            f"stress.{next(iter(changed), 'name')}",
            next(iter(changed.values()), self.name),
            f"off with scenario.vehicles={scenario.vehicles}: the perturbations are of S alone "
            "(scenario.vehicles=1)",
        )
        require(
            self.braking_shortfall_mps2 < -scenario.ego_accel_min_mps2,
            "stress.braking_shortfall_mps2",
            self.braking_shortfall_mps2,
            f"< -scenario.ego_accel_min_mps2 = {-scenario.ego_accel_min_mps2} m/s^2 (the ego must keep "
            "some braking)",
        )
        # [m] the excesses widen Eq. 8's gap range by this much at each end
        widening_m = self.lc_noise_excess_m - scenario.lc_aggr_coeff_m * self.q_a_excess
        shortest_m = scenario.lc_gap_min_m - widening_m
        require(
            shortest_m > scenario.step_travel_m,
            "stress.lc_noise_excess_m",
            [self.lc_noise_excess_m, self.q_a_excess],
            f"an excess (with q_a_excess) that keeps S's shortest lane-change gap ({shortest_m:g} m) "
            f"longer than one step of travel ({scenario.step_travel_m:g} m)",
        )
        last_change_m = scenario.latest_lane_change_m(widening_m)
        require(
            scenario.changes_before_ramp(last_change_m),
            "stress.lc_noise_excess_m",
            [self.lc_noise_excess_m, self.q_a_excess],
            f"an excess (with q_a_excess) that still puts route-3 S in lane 2 before the ramp at "
            f"{diverge_position_m():.0f} m (its latest change now at {last_change_m:.0f} m)",
        )
        require(
            scenario.step_s <= self.s_brake_duration_s <= scenario.episode_s,
            "stress.s_brake_duration_s",
            self.s_brake_duration_s,
            f"a duration in [scenario.step_s, scenario.episode_s] = [{scenario.step_s}, "
            f"{scenario.episode_s}] s",
        )


# ------------------------------------------------------------------------- prediction
class PredictionKind(str, Enum):
    oracle = "oracle"
    uniform = "uniform"
    noisy = "noisy"
    overconfident = "overconfident"
    shared_q = "shared_q"  # the true p_i and support; the two gaps share q_a (Eq. 8), so Adapt narrows the second


@dataclass
class PredictionBase:
    """Fields every prediction config has; a model class that declares no schema of its own gets this one."""

    _target_: str = "???"  # the PredictionModel class
    name: str = "???"  # config name, e.g. oracle


@dataclass
class PredictionConfig(PredictionBase):
    """How route probabilities and parameter supports given to planners relate to the truth (the built-in models)."""

    _target_: str = "spap.prediction.model.PaperPrediction"
    name: PredictionKind = PredictionKind.oracle
    prob_noise_sigma: float = 0.0  # [-] log-normal perturbation of p_i (noisy only)
    # [-] lane-change gap support scaled about its centre (< 1: overconfident)
    support_scale: float = 1.0
    # Adapt and Traj use where S's first lane change was seen (false: forget it)
    adapt_first_change: bool = True
    # Adapt narrows S's speed-parameter box from its observed acceleration
    adapt_s_speed: bool = False
    # [m/s^2] how exactly S's acceleration is observed (adapt_s_speed)
    s_accel_tolerance_mps2: float = 0.01

    def __post_init__(self) -> None:
        require(
            self.s_accel_tolerance_mps2 >= 0,
            "prediction.s_accel_tolerance_mps2",
            self.s_accel_tolerance_mps2,
            ">= 0 m/s^2",
        )
        require(
            self.prob_noise_sigma >= 0, "prediction.prob_noise_sigma", self.prob_noise_sigma, ">= 0"
        )
        require(
            0 <= self.support_scale <= 1,
            "prediction.support_scale",
            self.support_scale,
            "in [0, 1]",
        )


# ---------------------------------------------------------------------------- backend
class BackendKind(str, Enum):
    loky = "loky"
    dask = "dask"


@dataclass
class BackendConfig:
    """Where episodes run: joblib's loky worker processes, or a dask.distributed cluster."""

    name: BackendKind = BackendKind.loky
    # [episodes] per task; ours: amortises task overhead, keeps the bar moving
    chunk_episodes: int = 25
    # dask only: tcp://HOST:PORT of a running scheduler; null = a LocalCluster
    address: str | None = None
    # [s] dask only: how long to wait for the scheduler at ``address``
    connect_timeout_s: float = 10.0
    # [s] dask only: how long a sweep waits with no worker at all before it stops
    no_worker_timeout_s: float = 60.0
    # dask only, a tls:// address: the CA, this client's certificate and its key (PEM files)
    tls_ca_file: str | None = None
    tls_cert_file: str | None = None
    tls_key_file: str | None = None

    def __post_init__(self) -> None:
        require(self.chunk_episodes >= 1, "backend.chunk_episodes", self.chunk_episodes, ">= 1")
        files = {
            "tls_ca_file": self.tls_ca_file,
            "tls_cert_file": self.tls_cert_file,
            "tls_key_file": self.tls_key_file,
        }
        tls = self.address is not None and self.address.startswith("tls://")
        for key, path in files.items():
            if tls:
                require(
                    path is not None,
                    f"backend.{key}",
                    path,
                    "a PEM file: a tls:// address needs "
                    "tls_ca_file, tls_cert_file and tls_key_file (docs/scale.md)",
                )
            if path is not None:
                require(tls, f"backend.{key}", path, "only with a tls:// backend.address")
                require(Path(path).is_file(), f"backend.{key}", path, "an existing PEM file")
        require(
            self.connect_timeout_s > 0, "backend.connect_timeout_s", self.connect_timeout_s, "> 0"
        )
        require(
            self.no_worker_timeout_s > 0,
            "backend.no_worker_timeout_s",
            self.no_worker_timeout_s,
            "> 0",
        )
        if self.address is not None:
            require(
                BackendKind(self.name) is BackendKind.dask,
                "backend.address",
                self.address,
                "no address with backend=loky (use backend=dask)",
            )
            require(
                str(self.address).startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")),
                "backend.address",
                self.address,
                "a scheduler address such as tcp://HOST:8786",
            )


class OnFailure(str, Enum):
    """What a sweep does when code raises on an episode (``on_failure``)."""

    stop = "stop"  # stop the run, naming the planner and the episode, with the traceback once
    # record the episode in failures.csv and go on; no claim holds over the run
    carry_on = "carry_on"


# ---------------------------------------------------------------------------- tracking
class TrackingKind(str, Enum):
    mlflow = "mlflow"
    none = "none"


TRACKING_SCHEMES = ("sqlite", "http", "https", "postgresql", "mysql", "mssql", "databricks", "file")


@dataclass
class TrackingConfig:
    """Where a run is logged (spap.tracking): an MLflow tracking store, or nowhere."""

    name: TrackingKind = TrackingKind.mlflow
    # MLflow tracking URI; a relative sqlite path is from the working folder
    uri: str = DEFAULT_TRACKING_URI
    # MLflow experiment; null: the pipeline's name (sweep, table1, ...)
    experiment: str | None = None
    # [files] more recordings than this are logged as a list of paths
    recordings_copied_max: int = 20
    file_copied_max_mb: float = 100.0  # [MB] a larger result file is logged as its path, not copied
    # [s] how long a finished run waits for its logging before warning
    finish_timeout_s: float = 300.0

    def __post_init__(self) -> None:
        scheme = str(self.uri).split(":", 1)[0] if ":" in str(self.uri) else ""
        require(
            scheme in TRACKING_SCHEMES,
            "tracking.uri",
            self.uri,
            f"an MLflow tracking URI with a scheme from {', '.join(TRACKING_SCHEMES)} "
            f"(e.g. {DEFAULT_TRACKING_URI} or http://127.0.0.1:5000)",
        )
        if self.experiment is not None:
            require(
                str(self.experiment).strip() != "",
                "tracking.experiment",
                self.experiment,
                "a non-empty MLflow experiment name, or null (the pipeline's name)",
            )
        require(
            self.recordings_copied_max >= 0,
            "tracking.recordings_copied_max",
            self.recordings_copied_max,
            ">= 0",
        )
        require(
            self.file_copied_max_mb > 0,
            "tracking.file_copied_max_mb",
            self.file_copied_max_mb,
            "> 0",
        )
        require(
            self.finish_timeout_s > 0, "tracking.finish_timeout_s", self.finish_timeout_s, "> 0"
        )
