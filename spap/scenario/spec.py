"""One episode's randomness, drawn from (seed, episode) only.

Episode K of seed S is the same episode for every planner, worker count,
backend and chunking: everything random about it is drawn here, in a fixed
order, from ``np.random.SeedSequence([S, K])``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spap.config.schema import AggressivenessConfig, ScenarioConfig, StressConfig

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

    @property
    def lane_change_points_m(self) -> tuple[float, float]:
        """[m] (d_lc^1, d_lc^2); route 1 makes only the first change."""
        first = self.lc0_m + self.lc_gaps_m[0]
        return first, first + self.lc_gaps_m[1]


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
    sampled_probs = rng.dirichlet([scenario.route_prob_concentration] * 3)
    route_u = rng.random()
    q_a = rng.uniform(
        aggressiveness.q_min - stress.q_a_excess, aggressiveness.q_max + stress.q_a_excess
    )
    noise = rng.uniform(-1.0, 1.0, size=2) * (
        scenario.lc_noise_halfwidth_m + stress.lc_noise_excess_m
    )
    ego_v0 = rng.uniform(scenario.ego_speed0_mps[0], scenario.ego_speed0_mps[1])
    s_gap0 = rng.uniform(scenario.s_gap0_m[0], scenario.s_gap0_m[1])
    s_v0 = rng.uniform(scenario.s_speed0_mps[0], scenario.s_speed0_mps[1])

    probs = np.asarray(
        scenario.route_probs if scenario.route_probs is not None else sampled_probs, dtype=float
    )
    probs = probs / probs.sum()
    route = 1 + int(np.searchsorted(np.cumsum(probs), route_u, side="right"))
    route = min(route, 3)
    gaps = scenario.lc_aggr_coeff_m * q_a + scenario.lc_const_m + noise
    s_d0 = scenario.ego_start_m + s_gap0
    gain, accel_max = scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2
    if scenario.s_speed_gain_box_per_s is not None or scenario.s_accel_max_box_mps2 is not None:
        # its own stream: the draws above stay as they were
        speed_rng = episode_rng(seed, episode, S_SPEED_STREAM)
        gain = float(speed_rng.uniform(*scenario.s_speed_gain_range_per_s))
        accel_max = float(speed_rng.uniform(*scenario.s_accel_max_range_mps2))
    return EpisodeSpec(
        seed=seed,
        episode=episode,
        route_probs=(float(probs[0]), float(probs[1]), float(probs[2])),
        route=route,
        q_a=float(q_a),
        lc_gaps_m=(float(gaps[0]), float(gaps[1])),
        lc0_m=s_d0 + scenario.lc0_offset_m,
        ego_d0_m=scenario.ego_start_m,
        ego_v0_mps=float(ego_v0),
        s_d0_m=float(s_d0),
        s_v0_mps=float(s_v0),
        s_speed_gain_per_s=gain,
        s_accel_max_mps2=accel_max,
    )
