"""The prediction P = {(r_i, p_i, f_i(w_i))} a planner is given at the start of an episode.

Routes are 1, 2, 3 (index 0, 1, 2 in arrays). Route 1's parameter is its one
lane-change gap; routes 2 and 3 have two gaps, each distributed as Eq. 8's gap
``f`` (independent draws in the planners' model; the supports are exact).
Prediction models (config group ``prediction``) differ in what they tell:

- ``oracle``: the episode's true p_i and the true gap support;
- ``uniform``: the true support, p_i = 1/3;
- ``noisy``: the true support, p_i * exp(sigma * N(0, 1)) renormalised;
- ``overconfident``: the true p_i and a support narrower than the truth
  (not conservative: Theorem 3.1 does not apply);
- ``shared_q``: the true p_i and support, and the two gaps share S's q_a (as the
  truth does, Eq. 8): once the first change is seen, q_a is known to lie where
  that gap allows, which narrows the second gap (ours; a uniform q_a over that
  range stands for its posterior, the support is exact).

Planners not told S's aggressiveness assume q_a in [-1, 1] (the paper's range);
"+agg" planners are told q_a, which narrows the gap's support to the noise alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spap.config.schema import PredictionConfig, PredictionKind, ScenarioConfig
from spap.prediction.gaps import GapDistribution
from spap.scenario.spec import PREDICTION_STREAM, EpisodeSpec, episode_rng
from spap.network import diverge_position_m

N_ROUTES = 3
Q_RANGE = (-1.0, 1.0)  # paper Eq. 8


@dataclass(frozen=True)
class Prediction:
    """P for one episode.

    probs: (3,) prior p_i of routes 1..3, non-negative, summing to 1.
    gap: distribution f of each lane-change gap [m] (shared by the routes).
    lc0_m: d_lc^0 [m], where S starts indicating (observed).
    diverge_m: [m] where route 3 leaves the ego's lane by the ramp (road geometry).
    uses_first_change: whether Adapt narrows the first change's point to where it was seen (the default; false
        reads Alg. 2 line 5 literally: Traj gets the unadapted f_i for it).
    """

    probs: np.ndarray
    gap: GapDistribution
    lc0_m: float
    diverge_m: float
    uses_first_change: bool = True  # Adapt narrows the first change's point to where it was seen (config key)
    shared_q_eq8: tuple[float, float, float, float, float] | None = None  # (d_a, d_c, w, q_lo, q_hi) for shared_q

    def second_gap(self, first_gap_low_m: float, first_gap_high_m: float) -> GapDistribution:
        """The second gap's distribution once the first gap is known to lie in [low, high]: ``gap`` itself,
        unless the gaps share q_a (``shared_q``): then Eq. 8 over the q_a that first gap allows."""
        if self.shared_q_eq8 is None:
            return self.gap
        d_a, d_c, w, q_lo, q_hi = self.shared_q_eq8
        if d_a != 0:
            ends = sorted(((first_gap_low_m - d_c - w) / d_a, (first_gap_high_m - d_c + w) / d_a))
            q_lo, q_hi = max(q_lo, ends[0]), min(q_hi, ends[1])
        if q_lo > q_hi:  # the first gap is outside this model: keep the unconditioned gap (conservative)
            return self.gap
        return GapDistribution.from_eq8(d_a, d_c, w, q_lo, q_hi)

    def validate(self) -> None:
        """Shapes and probabilities; raises ValueError."""
        if self.probs.shape != (N_ROUTES,):
            raise ValueError(f"probs has shape {self.probs.shape}, expected ({N_ROUTES},)")
        if np.any(self.probs < 0) or not np.isclose(self.probs.sum(), 1.0):
            raise ValueError(f"probs {self.probs} must be non-negative and sum to 1")
        if self.gap.low_m <= 0:
            raise ValueError(f"lane-change gaps must be positive, support starts at {self.gap.low_m}")


def route_probabilities(spec: EpisodeSpec, config: PredictionConfig) -> np.ndarray:
    """(3,) the p_i the prediction model tells for episode ``spec``."""
    true = np.asarray(spec.route_probs, dtype=float)
    kind = PredictionKind(config.name)
    if kind is PredictionKind.uniform:
        return np.full(N_ROUTES, 1.0 / N_ROUTES)
    if kind is PredictionKind.noisy:
        rng = episode_rng(spec.seed, spec.episode, PREDICTION_STREAM)
        noisy = true * np.exp(config.prob_noise_sigma * rng.standard_normal(N_ROUTES))
        return noisy / noisy.sum()
    return true


def build_prediction(spec: EpisodeSpec, scenario: ScenarioConfig, config: PredictionConfig,
                     told_q_a: float | None = None) -> Prediction:
    """The prediction a planner gets for ``spec`` (``told_q_a`` for "+agg" planners); planners not told
    S's aggressiveness assume Q_RANGE, whatever the population of drivers is."""
    q_lo, q_hi = (told_q_a, told_q_a) if told_q_a is not None else Q_RANGE
    gap = GapDistribution.from_eq8(scenario.lc_aggr_coeff_m, scenario.lc_const_m, scenario.lc_noise_halfwidth_m,
                                   q_lo, q_hi, support_scale=config.support_scale)
    shared = PredictionKind(config.name) is PredictionKind.shared_q
    prediction = Prediction(probs=route_probabilities(spec, config), gap=gap, lc0_m=spec.lc0_m,
                            diverge_m=diverge_position_m(), uses_first_change=config.adapt_first_change,
                            shared_q_eq8=(scenario.lc_aggr_coeff_m, scenario.lc_const_m, scenario.lc_noise_halfwidth_m,
                                          q_lo, q_hi) if shared else None)
    prediction.validate()
    return prediction
