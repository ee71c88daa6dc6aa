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
S's longitudinal parameters (its speed gain and maximum acceleration) are part of w too: every built-in
model gives their true support, the scenario's box (a point unless ``scenario=uncertain_speed``), and with
``adapt_s_speed`` lets Adapt narrow it from S's observed speed.

Every model, these and a user's (docs/extending.md), is a ``PredictionModel``: it turns what a
prediction model may see of an episode (``PredictionInput``) into P. The config's ``_target_``
names the class; its ``config_class`` types the config.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from spap.config.plugins import import_subclass
from spap.config.schema import PredictionBase, PredictionConfig, PredictionKind, ScenarioConfig
from spap.errors import PredictionError
from spap.network import diverge_position_m
from spap.prediction.gaps import GapDistribution
from spap.scenario.spec import PREDICTION_STREAM, EpisodeSpec, episode_rng
from spap.scenario.speed_box import SpeedBox, SpeedNarrowing
from spap.scenario.vehicle import SurroundingSpec

N_ROUTES = 3
"""The routes S may take: 1 ends in lane 1, 2 ends in the ego's lane, 3 leaves by the off-ramp."""
Q_RANGE = (-1.0, 1.0)
"""[-] The range of S's aggressiveness q_a (paper Eq. 8): -1 timid, 1 aggressive."""


@dataclass(frozen=True)
class Prediction:
    """P for one episode.

    probs: (3,) prior p_i of routes 1..3, non-negative, summing to 1.
    gap: distribution f of each lane-change gap [m] (shared by the routes).
    lc0_m: d_lc^0 [m], where S starts indicating (observed).
    diverge_m: [m] where route 3 leaves the ego's lane by the ramp (road geometry).
    uses_first_change: whether Adapt narrows the first change's point to where it was seen (the default; false
        reads Alg. 2 line 5 literally: Traj gets the unadapted f_i for it).
    s_speed_box: the support of S's longitudinal parameters (its speed gain and maximum acceleration, uniform
        over the box); None: the scenario's (a point unless ``scenario=uncertain_speed``).
    s_speed_narrowing: with a value, Adapt narrows that box from S's observed speed (``SpeedBox.narrowed``);
        None: it does not (the default, as the paper's Adapt).
    """

    probs: np.ndarray
    gap: GapDistribution
    lc0_m: float
    diverge_m: float
    # Adapt narrows the first change's point to where it was seen (config key)
    uses_first_change: bool = True
    # (d_a, d_c, w, q_lo, q_hi) for shared_q
    shared_q_eq8: tuple[float, float, float, float, float] | None = None
    s_speed_box: SpeedBox | None = None  # S's (k, a_max) support; None: the scenario's
    # how Adapt narrows s_speed_box; None: it does not
    s_speed_narrowing: SpeedNarrowing | None = None

    @cached_property
    def prior_array(self) -> np.ndarray:
        """``probs`` as a contiguous float64 array (Adapt's compiled arithmetic reads it every step)."""
        return np.ascontiguousarray(self.probs, dtype=float)

    def second_gap(self, first_gap_low_m: float, first_gap_high_m: float) -> GapDistribution:
        """The second gap's distribution once the first gap is known to lie in [low, high]: ``gap`` itself,
        unless the gaps share q_a (``shared_q``): then Eq. 8 over the q_a that first gap allows."""
        if self.shared_q_eq8 is None:
            return self.gap
        d_a, d_c, w, q_lo, q_hi = self.shared_q_eq8
        if d_a != 0:
            ends = sorted(((first_gap_low_m - d_c - w) / d_a, (first_gap_high_m - d_c + w) / d_a))
            q_lo, q_hi = max(q_lo, ends[0]), min(q_hi, ends[1])
        # the first gap is outside this model: keep the unconditioned gap (conservative)
        if q_lo > q_hi:
            return self.gap
        return GapDistribution.from_eq8(d_a, d_c, w, q_lo, q_hi)

    def validate(self) -> None:
        """Shapes and probabilities; raises ValueError."""
        if not isinstance(self.probs, np.ndarray) or self.probs.shape != (N_ROUTES,):
            raise ValueError(
                f"probs is {self.probs!r}, expected a numpy array of shape ({N_ROUTES},)"
            )
        # in Python floats (numpy's calls on three numbers cost more than the checks); the sum is numpy's and
        # "close" is np.isclose's default tolerance (rtol 1e-5, atol 1e-8)
        shares = self.probs.tolist()
        if (
            not all(math.isfinite(share) and share >= 0 for share in shares)
            or abs(float(self.probs.sum()) - 1.0) > 1e-8 + 1e-5
        ):
            raise ValueError(f"probs {self.probs} must be finite, non-negative and sum to 1")
        if not isinstance(self.gap, GapDistribution):
            raise ValueError(f"gap is {self.gap!r}, expected a GapDistribution")
        if self.gap.low_m <= 0 or self.gap.width_a_m < 0 or self.gap.width_b_m < 0:
            raise ValueError(
                f"lane-change gaps must be positive with non-negative widths, got {self.gap}"
            )
        box = self.s_speed_box
        if box is not None and not (
            isinstance(box, SpeedBox)
            and 0 < box.gain_low_per_s <= box.gain_high_per_s
            and 0 < box.accel_max_low_mps2 <= box.accel_max_high_mps2
        ):
            raise ValueError(
                f"s_speed_box is {box!r}, expected a SpeedBox with 0 < low <= high for both parameters"
            )

    def covers(self, spec: EpisodeSpec) -> bool:
        """Whether this prediction is conservative for S of ``spec`` (Theorem 3.1's assumption)."""
        return self.covers_vehicle(spec.vehicles[0])

    def covers_vehicle(self, vehicle: SurroundingSpec) -> bool:
        """Whether this prediction is conservative for ``vehicle``: its true route has p > 0 and its true
        lane-change gaps lie in the supports (the second given the first), its speed law in the box."""
        first, second = vehicle.lc_gaps_m
        if self.probs[vehicle.route - 1] <= 0 or not self.gap.low_m <= first <= self.gap.high_m:
            return False
        if self.s_speed_box is not None and not self.s_speed_box.contains(
            vehicle.speed_gain_per_s, vehicle.accel_max_mps2
        ):
            return False
        if vehicle.route == 1:
            return True
        later = self.second_gap(first, first)
        return bool(later.low_m <= second <= later.high_m)


@dataclass(frozen=True)
class PredictionInput:
    """What a prediction model may see of an episode before step 0.

    Never here, so a model cannot use them: S's true route, its lane-change points, its q_a (except for
    "+agg" planners, who are told it) and anything later than step 0.
    """

    seed: int  # root seed of the run
    episode: int  # episode id K
    # (3,) the route prior of this episode's S (what a perfect route classifier outputs)
    route_probs: np.ndarray
    lc0_m: float  # [m] d_lc^0, where S starts indicating right (observed)
    ego_v0_mps: float  # [m/s] the ego's initial speed
    s_gap0_m: float  # [m] S's initial position ahead of the ego
    s_v0_mps: float  # [m/s] S's initial speed
    told_q_a: float | None  # S's aggressiveness, for "+agg" planners only (None otherwise)
    scenario: ScenarioConfig  # the road, the episode length and Eq. 8's constants (public)
    vehicle: int = 1  # [-] which surrounding vehicle (1: S; 2..K with scenario.vehicles > 1)

    @cached_property
    def rng(self) -> np.random.Generator:
        """The vehicle's own prediction stream (the same for every planner): the episode's prediction stream
        for S, ``SeedSequence([seed, episode, PREDICTION_STREAM, j])`` for vehicle j. Made on first use (a
        generator costs ~10 us; most models draw nothing)."""
        if self.vehicle == 1:
            return episode_rng(self.seed, self.episode, PREDICTION_STREAM)
        return np.random.default_rng(
            np.random.SeedSequence([self.seed, self.episode, PREDICTION_STREAM, self.vehicle])
        )

    @classmethod
    def of(
        cls,
        spec: EpisodeSpec,
        scenario: ScenarioConfig,
        told_q_a: float | None,
        vehicle: int = 1,
    ) -> PredictionInput:
        """What may be seen of surrounding vehicle ``vehicle`` of ``spec`` (its stream: ``rng``)."""
        seen = spec.vehicles[vehicle - 1]
        return cls(
            seed=spec.seed,
            episode=spec.episode,
            route_probs=np.asarray(seen.route_probs, dtype=float),
            lc0_m=seen.lc0_m,
            ego_v0_mps=spec.ego_v0_mps,
            s_gap0_m=seen.d0_m - spec.ego_d0_m,
            s_v0_mps=seen.v0_mps,
            told_q_a=told_q_a,
            scenario=scenario,
            vehicle=vehicle,
        )


class PredictionModel(ABC):
    """Turns what may be seen of an episode into P; subclasses implement ``predict``."""

    config_class: ClassVar[type] = PredictionBase  # the schema of this model's config files

    def __init__(self, config: Any, scenario: ScenarioConfig) -> None:
        self.config = config
        self.scenario = scenario

    @abstractmethod
    def predict(self, seen: PredictionInput) -> Prediction:
        """P for the episode ``seen`` describes."""

    @staticmethod
    def q_range(seen: PredictionInput) -> tuple[float, float]:
        """The q_a a model may assume: the told one, else the paper's range."""
        return (seen.told_q_a, seen.told_q_a) if seen.told_q_a is not None else Q_RANGE

    def eq8_gap(self, seen: PredictionInput, support_scale: float = 1.0) -> GapDistribution:
        """Eq. 8's gap over ``q_range``."""
        q_lo, q_hi = self.q_range(seen)
        sc = seen.scenario
        return GapDistribution.from_eq8(
            sc.lc_aggr_coeff_m,
            sc.lc_const_m,
            sc.lc_noise_halfwidth_m,
            q_lo,
            q_hi,
            support_scale=support_scale,
        )


class PaperPrediction(PredictionModel):
    """The built-in models (``oracle``, ``uniform``, ``noisy``, ``overconfident``, ``shared_q``)."""

    config_class = PredictionConfig

    def predict(self, seen: PredictionInput) -> Prediction:
        config, sc = self.config, seen.scenario
        q_lo, q_hi = self.q_range(seen)
        shared = PredictionKind(config.name) is PredictionKind.shared_q
        return Prediction(
            probs=self.route_probabilities(seen),
            gap=self.eq8_gap(seen, config.support_scale),
            lc0_m=seen.lc0_m,
            diverge_m=diverge_position_m(),
            uses_first_change=config.adapt_first_change,
            shared_q_eq8=(sc.lc_aggr_coeff_m, sc.lc_const_m, sc.lc_noise_halfwidth_m, q_lo, q_hi)
            if shared
            else None,
            s_speed_box=SpeedBox.of(sc),
            s_speed_narrowing=SpeedNarrowing.of(sc, config.s_accel_tolerance_mps2)
            if config.adapt_s_speed
            else None,
        )

    def route_probabilities(self, seen: PredictionInput) -> np.ndarray:
        """(3,) the p_i this model tells."""
        kind = PredictionKind(self.config.name)
        if kind is PredictionKind.uniform:
            return np.full(N_ROUTES, 1.0 / N_ROUTES)
        if kind is PredictionKind.noisy:
            noisy = seen.route_probs * np.exp(
                self.config.prob_noise_sigma * seen.rng.standard_normal(N_ROUTES)
            )
            normalised: np.ndarray = noisy / noisy.sum()
            return normalised
        return seen.route_probs


def prediction_class(target: str) -> type[PredictionModel]:
    """The PredictionModel subclass named by a prediction config's ``_target_``."""
    return import_subclass("prediction", target, PredictionModel)


def build_prediction(
    spec: EpisodeSpec,
    scenario: ScenarioConfig,
    config: Any,
    told_q_a: float | None = None,
    vehicle: int = 1,
) -> Prediction:
    """The prediction a planner gets for surrounding vehicle ``vehicle`` of ``spec`` (``told_q_a`` for "+agg"
    planners) from the model ``config._target_`` names; a PredictionError if the model's P is not one."""
    model = prediction_class(config._target_)(config, scenario)
    prediction = model.predict(PredictionInput.of(spec, scenario, told_q_a, vehicle))
    if not isinstance(prediction, Prediction):
        raise PredictionError(
            f"prediction model {config.name} returned {prediction!r}: expected a spap.api.Prediction"
        )
    try:
        prediction.validate()
    except ValueError as exc:
        raise PredictionError(
            f"prediction model {config.name} returned a P that is not one: {exc}"
        ) from None
    return prediction
