"""Typed schemas of the planner config group (conf/planner/*.yaml).

A planner config file names its class in ``_target_``; the class names its schema as its
``config_class``, which types and checks the file's keys (``spap.config.plugins``: the same for a
user's planner). Units in the field comments; docs/parameters.md lists the reasons.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from omegaconf import MISSING

from spap.config.checks import require, require_all

QP_SOLVERS = ("daqp", "osqp")


class RewardModel(str, Enum):
    """How SPAP's ExpectedReward values a sample (planner.reward_model; docs/reproduction.md)."""

    # each sample's best follow-up knows the sample from now on (Eq. 4 as written)
    sampled = "sampled"
    # ours: the follow-up keeps to the union set until Adapt would reveal the sample
    adaptive = "adaptive"
    # ours: one follow-up for every sample until its reveal, then each sample's own
    recourse = "recourse"


class LeaderRule(str, Enum):
    """Which S the IDM baselines follow (our reading of the paper, docs/scenario.md)."""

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
    # [m/s] v_0, = scenario.desired_speed (paper: IDM rows stay below 25)
    desired_speed_mps: float = 25.0
    time_headway_s: float = 1.2  # [s] T, ours
    standstill_gap_m: float = 4.0  # [m] s_0 bumper-to-bumper, ours
    max_accel_mps2: float = 1.5  # [m/s^2] a, ours
    comfortable_decel_mps2: float = 2.0  # [m/s^2] b, ours
    accel_exponent: float = 4.0  # [-] delta, the usual IDM value

    def __post_init__(self) -> None:
        require(
            self.desired_speed_mps > 0, "planner.desired_speed_mps", self.desired_speed_mps, "> 0"
        )
        require(self.time_headway_s >= 0, "planner.time_headway_s", self.time_headway_s, ">= 0")
        require(
            self.standstill_gap_m >= 0, "planner.standstill_gap_m", self.standstill_gap_m, ">= 0"
        )
        require(self.max_accel_mps2 > 0, "planner.max_accel_mps2", self.max_accel_mps2, "> 0")
        require(
            self.comfortable_decel_mps2 > 0,
            "planner.comfortable_decel_mps2",
            self.comfortable_decel_mps2,
            "> 0",
        )
        require(self.accel_exponent > 0, "planner.accel_exponent", self.accel_exponent, "> 0")


def threshold_check(value: object) -> tuple[str, object, bool, str]:
    """The check of ``planner.safety_threshold_m`` (delta_d_s [m]): a number >= 0. It has no default in
    code: the planner files set it to ``${scenario.min_gap_m}``, so d_m is written in one place."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0
    return (
        "planner.safety_threshold_m",
        value,
        ok,
        ">= 0 [m] (the planner files give ${scenario.min_gap_m})",
    )


@dataclass
class SpapPlannerConfig(PlannerConfig):
    """SPAP's parameters (all ours except N_s's default, the paper's sweet spot)."""

    n_samples: int = 50  # [-] N_s, samples per feasible route (paper Table II: 50)
    accel_step_mps2: float = 0.5  # [m/s^2] delta_a of the action grid
    # [s] planning horizon: time to stop from 30 m/s at a_min, or reach it from 15
    horizon_s: float = 8.0
    safety_threshold_m: float = (
        MISSING  # [m] delta_d_s: its planner file gives ${scenario.min_gap_m}
    )
    gap_weight_per_s: float = 0.01  # [1/s] w in phi: (m/s) of mean speed traded per m of MinGap
    gap_cap_m: float = 30.0  # [m] MinGap counted in phi up to this
    reward_horizon_s: float = 1.0  # [s] horizon of Q in ExpectedReward (<= horizon_s), calibrated
    # paper Alg. 1 calls Alg. 3 per action, which draws its own N_s samples
    samples_per_action: bool = True
    # sampled: Eq. 4 as written; adaptive, recourse: ours
    reward_model: RewardModel = RewardModel.sampled
    # [s] ours, off: (m/s) of phi traded per (m/s^2) of change from the last action
    comfort_weight_s: float = 0.0

    def __post_init__(self) -> None:
        checks: list[tuple[str, object, bool, str]] = [
            ("planner.n_samples", self.n_samples, self.n_samples >= 1, ">= 1"),
            ("planner.accel_step_mps2", self.accel_step_mps2, self.accel_step_mps2 > 0, "> 0"),
            ("planner.horizon_s", self.horizon_s, self.horizon_s > 0, "> 0"),
            threshold_check(self.safety_threshold_m),
            ("planner.gap_weight_per_s", self.gap_weight_per_s, self.gap_weight_per_s >= 0, ">= 0"),
            ("planner.gap_cap_m", self.gap_cap_m, self.gap_cap_m >= 0, ">= 0"),
            (
                "planner.reward_horizon_s",
                self.reward_horizon_s,
                0 < self.reward_horizon_s <= self.horizon_s,
                "in (0, horizon_s]",
            ),
            ("planner.comfort_weight_s", self.comfort_weight_s, self.comfort_weight_s >= 0, ">= 0"),
        ]
        require_all(checks)


@dataclass
class GreedyPlannerConfig(PlannerConfig):
    """Worst-case greedy: SPAP's SafetyEval, no ExpectedReward (all ours: the ablation isolating Alg. 3)."""

    accel_step_mps2: float = 0.5  # [m/s^2] delta_a of the action grid, SPAP's
    horizon_s: float = 8.0  # [s] SafetyEval's horizon, SPAP's
    safety_threshold_m: float = (
        MISSING  # [m] delta_d_s: its planner file gives ${scenario.min_gap_m}
    )

    def __post_init__(self) -> None:
        require_all(
            [
                ("planner.accel_step_mps2", self.accel_step_mps2, self.accel_step_mps2 > 0, "> 0"),
                ("planner.horizon_s", self.horizon_s, self.horizon_s > 0, "> 0"),
                threshold_check(self.safety_threshold_m),
            ]
        )


@dataclass
class MpcPlannerConfig(PlannerConfig):
    """MPC's parameters (all ours)."""

    horizon_s: float = 8.0  # [s] same horizon as SPAP, for a fair comparison
    block_s: float = 0.5  # [s] accelerations held over blocks of this length after the first step
    accel_weight: float = 1.0  # [s^2] w_a: comfort, (m/s)^2 of speed error per (m/s^2)^2
    jerk_weight: float = 1.0  # [s^2] w_j: smoothness between consecutive accelerations
    safety_threshold_m: float = (
        MISSING  # [m] delta_d_s: its planner file gives ${scenario.min_gap_m}
    )
    margin_m: float = 0.05  # [m] extra gap that absorbs the solver's tolerance
    qp_solver: str = "daqp"  # daqp (dual active set, exact) or osqp (ADMM)
    solver_eps: float = 1e-4  # [-] OSQP eps_abs = eps_rel (every plan is verified afterwards)
    solver_max_iter: int = 20000  # [-] OSQP iteration cap
    fallback_accel_step_mps2: float = 0.5  # [m/s^2] grid of the safest-action fallback

    def __post_init__(self) -> None:
        checks: list[tuple[str, object, bool, str]] = [
            ("planner.horizon_s", self.horizon_s, self.horizon_s > 0, "> 0"),
            (
                "planner.block_s",
                self.block_s,
                0 < self.block_s <= self.horizon_s,
                "in (0, horizon_s]",
            ),
            ("planner.accel_weight", self.accel_weight, self.accel_weight >= 0, ">= 0"),
            ("planner.jerk_weight", self.jerk_weight, self.jerk_weight >= 0, ">= 0"),
            threshold_check(self.safety_threshold_m),
            ("planner.margin_m", self.margin_m, self.margin_m > 0, "> 0"),
            (
                "planner.qp_solver",
                self.qp_solver,
                self.qp_solver in QP_SOLVERS,
                " or ".join(QP_SOLVERS),
            ),
            ("planner.solver_eps", self.solver_eps, 0 < self.solver_eps < 1, "in (0, 1)"),
            (
                "planner.solver_max_iter",
                self.solver_max_iter,
                self.solver_max_iter >= 100,
                ">= 100",
            ),
            (
                "planner.fallback_accel_step_mps2",
                self.fallback_accel_step_mps2,
                self.fallback_accel_step_mps2 > 0,
                "> 0",
            ),
        ]
        require_all(checks)
