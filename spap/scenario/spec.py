"""One episode's randomness, drawn from (seed, episode) only.

Episode K of seed S is the same episode for every planner, worker count,
backend and chunking: everything random about it is drawn here, in a fixed
order, from ``np.random.SeedSequence([S, K])``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from spap.config.schema import AggressivenessConfig, ScenarioConfig, StressConfig
from spap.scenario.traffic import VehiclePath, modelled_path, place_vehicle
from spap.scenario.vehicle import SurroundingSpec

SPEC_STREAM = 0  # SeedSequence spawn key of the episode draws
PREDICTION_STREAM = 1  # of the prediction model's own noise (e.g. 'noisy')
PLANNER_STREAM = 2  # of a planner's sampling
CHECK_STREAM = 3  # of Table II's sampling check (its resampling of SPAP's samples)
# of S's longitudinal parameters (scenario=uncertain_speed): every other draw is unchanged
S_SPEED_STREAM = 4
# of a planner's samples of S's longitudinal parameters (ExpectedReward's joint draw)
PLANNER_SPEED_STREAM = 5
# of the noise on S's observed state (stress.s_position_noise_m, s_speed_noise_mps)
OBSERVATION_STREAM = 6
S_BRAKE_STREAM = 7  # of when S brakes (stress.s_brake_mps2)
# of surrounding vehicle j >= 2 (scenario.vehicles > 1): SeedSequence([seed, episode, TRAFFIC_STREAM, j])
TRAFFIC_STREAM = 8
NO_STRESS = StressConfig()


def episode_rng(seed: int, episode: int, stream: int) -> np.random.Generator:
    """Generator for one purpose (``stream``) of episode ``episode`` under root ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, episode, stream]))


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything that makes episode ``episode`` of ``seed`` what it is."""

    seed: int
    episode: int
    route_probs: tuple[float, float, float]  # (p1, p2, p3)
    route: int  # 1, 2 or 3
    q_a: float  # [-] aggressiveness in [-1, 1]
    lc_gaps_m: tuple[float, float]  # [m] (d_lc^1 - d_lc^0, d_lc^2 - d_lc^1)
    lc0_m: float  # [m] d_lc^0: S indicates right from here
    ego_d0_m: float  # [m]
    ego_v0_mps: float  # [m/s]
    s_d0_m: float  # [m]
    s_v0_mps: float  # [m/s]
    s_speed_gain_per_s: float  # [1/s] k of S's speed keeping a = clip(k (v_d - v), a_min, a_max)
    s_accel_max_mps2: float  # [m/s^2] S's a_max
    traffic: tuple[SurroundingSpec, ...] = ()  # vehicles 2..K (scenario.vehicles > 1), in order

    @cached_property
    def vehicles(self) -> tuple[SurroundingSpec, ...]:
        """Every surrounding vehicle, S (vehicle 1, the fields above) first."""
        s = SurroundingSpec(
            route_probs=self.route_probs,
            route=self.route,
            q_a=self.q_a,
            lc_gaps_m=self.lc_gaps_m,
            lc0_m=self.lc0_m,
            d0_m=self.s_d0_m,
            v0_mps=self.s_v0_mps,
            speed_gain_per_s=self.s_speed_gain_per_s,
            accel_max_mps2=self.s_accel_max_mps2,
        )
        return (s, *self.traffic)

    @property
    def lane_change_points_m(self) -> tuple[float, float]:
        """[m] S's (d_lc^1, d_lc^2); route 1 makes only the first change."""
        return self.vehicles[0].lane_change_points_m


def sample_episode(
    seed: int,
    episode: int,
    scenario: ScenarioConfig,
    aggressiveness: AggressivenessConfig,
    stress: StressConfig = NO_STRESS,
) -> EpisodeSpec:
    """Draw episode ``episode`` of ``seed``. The draw order is fixed: never reorder it. ``stress``'s excesses
    stretch the ranges of the same draws (q_a and the lane-change noise): off, they change nothing."""
    rng = episode_rng(seed, episode, SPEC_STREAM)
    probs, route, q_a, gaps = _draw_behaviour(rng, scenario, aggressiveness, stress)
    ego_v0 = rng.uniform(scenario.ego_speed0_mps[0], scenario.ego_speed0_mps[1])
    s_gap0 = rng.uniform(scenario.s_gap0_m[0], scenario.s_gap0_m[1])
    s_v0 = rng.uniform(scenario.s_speed0_mps[0], scenario.s_speed0_mps[1])
    s_d0 = scenario.ego_start_m + s_gap0
    gain, accel_max = scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2
    if _draws_speed_law(scenario):  # from its own stream: the draws above stay as they were
        gain, accel_max = _draw_speed_law(episode_rng(seed, episode, S_SPEED_STREAM), scenario)
    spec = EpisodeSpec(
        seed=seed,
        episode=episode,
        route_probs=probs,
        route=route,
        q_a=q_a,
        lc_gaps_m=gaps,
        lc0_m=s_d0 + scenario.lc0_offset_m,
        ego_d0_m=scenario.ego_start_m,
        ego_v0_mps=float(ego_v0),
        s_d0_m=float(s_d0),
        s_v0_mps=float(s_v0),
        s_speed_gain_per_s=gain,
        s_accel_max_mps2=accel_max,
    )
    if scenario.vehicles == 1:
        return spec
    placed, paths = [], [modelled_path(spec.vehicles[0], scenario)]
    for number in range(2, scenario.vehicles + 1):
        vehicle, path = _draw_vehicle(seed, episode, number, paths, scenario, aggressiveness)
        placed.append(vehicle)
        paths.append(path)
    return replace(spec, traffic=tuple(placed))


def _draw_behaviour(
    rng: np.random.Generator,
    scenario: ScenarioConfig,
    aggressiveness: AggressivenessConfig,
    stress: StressConfig,
) -> tuple[tuple[float, float, float], int, float, tuple[float, float]]:
    """A vehicle's route probabilities, route, q_a and lane-change gaps (Eq. 8), in this draw order. ``stress``'s
    excesses stretch the ranges of the same draws (q_a and the lane-change noise): off, they change nothing."""
    sampled_probs = rng.dirichlet([scenario.route_prob_concentration] * 3)
    route_u = rng.random()
    q_a = rng.uniform(
        aggressiveness.q_min - stress.q_a_excess, aggressiveness.q_max + stress.q_a_excess
    )
    noise = rng.uniform(-1.0, 1.0, size=2) * (
        scenario.lc_noise_halfwidth_m + stress.lc_noise_excess_m
    )
    # in Python floats, numpy's operations in numpy's order (a sum of three is ((p1 + p2) + p3) there too):
    # numpy's calls on three numbers cost more than the arithmetic
    raw = scenario.route_probs if scenario.route_probs is not None else sampled_probs.tolist()
    r1, r2, r3 = (float(share) for share in raw)
    total = r1 + r2 + r3
    p1, p2, p3 = r1 / total, r2 / total, r3 / total
    # the first route whose cumulative share exceeds the uniform draw (numpy's searchsorted, side="right"),
    # route 3 if none does (the shares' sum may round below the draw)
    route = 1 + (p1 <= route_u) + (p1 + p2 <= route_u)
    q_a = float(q_a)
    mean_gap_m = scenario.lc_aggr_coeff_m * q_a + scenario.lc_const_m
    return (
        (p1, p2, p3),
        route,
        q_a,
        (mean_gap_m + float(noise[0]), mean_gap_m + float(noise[1])),
    )


def _draws_speed_law(scenario: ScenarioConfig) -> bool:
    """Whether a vehicle's speed gain and maximum acceleration are drawn (from the scenario's box)."""
    return scenario.s_speed_gain_box_per_s is not None or scenario.s_accel_max_box_mps2 is not None


def _draw_speed_law(rng: np.random.Generator, scenario: ScenarioConfig) -> tuple[float, float]:
    """[1/s], [m/s^2] a vehicle's speed gain and maximum acceleration, uniform over the scenario's box."""
    gain = float(rng.uniform(*scenario.s_speed_gain_range_per_s))
    accel_max = float(rng.uniform(*scenario.s_accel_max_range_mps2))
    return gain, accel_max


def _draw_vehicle(
    seed: int,
    episode: int,
    number: int,
    earlier: list[VehiclePath],
    scenario: ScenarioConfig,
    aggressiveness: AggressivenessConfig,
) -> tuple[SurroundingSpec, VehiclePath]:
    """Surrounding vehicle ``number`` (>= 2) from a stream of its own: its route, q_a and gaps as S's are drawn,
    its speed law (when uncertain), then starts in lane 0 ahead of the ego until one keeps it clear of every
    ``earlier`` vehicle's path (``traffic.place_vehicle``): the earlier vehicles' draws never depend on it."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, episode, TRAFFIC_STREAM, number]))
    probs, route, q_a, gaps = _draw_behaviour(rng, scenario, aggressiveness, NO_STRESS)
    gain, accel_max = scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2
    if _draws_speed_law(scenario):
        gain, accel_max = _draw_speed_law(rng, scenario)

    def at_a_new_start() -> SurroundingSpec:  # its gap ahead of the ego, then its speed
        gap0_m = float(rng.uniform(scenario.traffic_gap0_m[0], scenario.traffic_gap0_m[1]))
        v0_mps = float(rng.uniform(scenario.s_speed0_mps[0], scenario.s_speed0_mps[1]))
        d0 = scenario.ego_start_m + gap0_m
        return SurroundingSpec(
            route_probs=probs,
            route=route,
            q_a=q_a,
            lc_gaps_m=gaps,
            lc0_m=d0 + scenario.lc0_offset_m,
            d0_m=d0,
            v0_mps=v0_mps,
            speed_gain_per_s=gain,
            accel_max_mps2=accel_max,
        )

    return place_vehicle(number, episode, at_a_new_start, earlier, scenario)
