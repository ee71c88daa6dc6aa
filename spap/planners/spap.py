"""SPAP and SPAP+agg: speculative planning with adaptive prediction (paper Algorithms 1-3).

Every decision, vectorised over actions x follow-ups x horizon (x samples):

- **Adapt** the prediction to S's lane history (``PredictionTracker``).
- **SafetyEval** (Alg. 2) against the union set, shared with MPC: ``spap.planners.safety``.
- **ExpectedReward** (Alg. 3): N_s samples of the entry point per feasible
  route, drawn afresh for every action (Alg. 1 calls Alg. 3 once per a_t;
  ``samples_per_action: false`` shares one set); for each sample, the best
  follow-up that keeps that sample safe within the reward horizon; Q of a
  plan is the sum of v_E over that horizon (Eq. 9). Weighted by p'_i. The
  reward horizon is shorter than the safety horizon: with the two equal, the
  best plan closes on S exactly at the horizon's end, which the next step
  pushes one step further, so SPAP would never close in.
- **Speculative planning** (Alg. 1): among safe actions the one with the
  largest phi(Omega, delta_d) = Omega / H + w * min(delta_d, cap) (ties: the
  larger acceleration, as Alg. 1's ">=" does). If no action is safe, the
  shared fallback (``safety.safest_action``).

Which code computes a decision (``SpapEvaluator.evaluate``), one path per job:

- S's motion known, ``reward_model: sampled`` (the paper's SPAP, every published row by default): one
  compiled pass, ``fused.spap_decision``.
- S's motion known, the reward models ``adaptive`` and ``recourse`` (ours), or Table II's sampling
  check (``keep_samples``: each sample's reward, not only their mean): the numpy path,
  ``evaluate_plain`` over the (H, A, F) rollouts. For the sampled model it computes the same floating
  point operations in the same order as the fused pass (its mean over samples is numpy's pairwise
  sum, which ``fused.pairwise_sum`` repeats), so the check measures the decisions the planner makes,
  bit for bit; ``tests/test_fused.py`` holds the two to that.
- S's speed parameters in a box (``scenario=uncertain_speed``): the fused pass for SafetyEval over the
  envelope, then ``joint_reward.expected_reward_joint`` for ExpectedReward over joint samples.

The loop-by-loop references every path is tested against live in ``tests/reference_spap.py``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from spap.config.checks import require
from spap.config.planners import RewardModel, SpapPlannerConfig
from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError
from spap.planners.base import Diagnostics, EpisodeContext, Planner
from spap.planners.fused import best_safe_action, gaps_cannot_jump, spap_decision
from spap.planners.fused_traffic import traffic_rewards
from spap.planners.joint_reward import expected_reward_joint, sample_paths
from spap.planners.kernels import best_reward_by_start, reward_after_reveal
from spap.planners.rollout import EgoRollouts, action_grid, entry_steps
from spap.planners.safety import (
    Conflict,
    ConflictWindow,
    SafetyEvaluator,
    SafetyResult,
    safest_action,
)
from spap.planners.traffic import (
    adapt_every_vehicle,
    compiled_traffic_safety,
    draws_count,
    route_edges,
    vehicle_trackers,
)
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.spec import PLANNER_SPEED_STREAM, PLANNER_STREAM, episode_rng
from spap.scenario.speed_box import SpeedBox
from spap.scenario.state import State


class Evaluation(NamedTuple):
    """Per-action results of one decision (A = number of actions)."""

    actions: np.ndarray  # (A,) [m/s^2]
    safe: np.ndarray  # (A,) Theta_t == 0
    min_gap_m: np.ndarray  # (A,) delta_d_t, MinGap over the union set
    expected_reward: np.ndarray  # (A,) Omega_t / H, mean ego speed over the horizon [m/s]
    window: ConflictWindow
    # (A, N) each sample's p'-weighted max Q / H [m/s]; mean = expected_reward
    reward_samples: np.ndarray | None = None


class SpapEvaluator:
    """SafetyEval (shared with MPC) and ExpectedReward (Alg. 3) for one decision; the planner's and the
    reference tests' entry point."""

    def __init__(
        self,
        scenario: ScenarioConfig,
        actions: np.ndarray,
        steps: int,
        threshold_m: float,
        reward_steps: int | None = None,
        keep_samples: bool = False,
        reward_model: RewardModel = RewardModel.sampled,
    ) -> None:
        self.safety = SafetyEvaluator(scenario, actions, steps, threshold_m, reward_steps)
        self.actions, self.reward_steps = actions, self.safety.reward_steps
        # also return each sample's reward (the sampling-sensitivity check)
        self.keep_samples = keep_samples
        self.reward_model = RewardModel(reward_model)

    def evaluate(
        self,
        state: State,
        adapted: AdaptedPrediction,
        entry_points_m: np.ndarray,
        diverge_m: float,
        s_params: tuple[np.ndarray, np.ndarray] | None = None,
        conflict: Conflict | None = None,
    ) -> Evaluation:
        """SafetyEval and ExpectedReward for every action: one compiled pass (``spap.planners.fused``) for the
        sampled reward model, the plain numpy path (``evaluate_plain``, the fused pass's reference) otherwise.

        ``entry_points_m``: samples of d_lc^2, (N,) shared by all actions or (A, N), one set per action.
        ``s_params``: when S's parameters are uncertain (``adapted.s_box`` not a point), the samples' speed
        gains [1/s] and maximum accelerations [m/s^2], each shaped like ``entry_points_m`` (as (1, N) or (A, N)):
        ExpectedReward then draws both jointly (``spap.planners.joint_reward``); the reward models other
        than ``sampled`` are not defined there. ``conflict``: this decision's ``SafetyEvaluator.conflict``, if
        the caller has it already.
        """
        s_known = adapted.s_box is None or adapted.s_box.is_point  # S's envelope is one trajectory
        if s_known and (self.reward_model is not RewardModel.sampled or self.keep_samples):
            return self.evaluate_plain(state, adapted, entry_points_m, diverge_m)
        if not s_known and self.reward_model is not RewardModel.sampled:
            raise ValueError(
                f"reward_model {self.reward_model.value} assumes S's motion is known (a point box)"
            )
        c = self.safety.conflict(state, adapted, diverge_m) if conflict is None else conflict
        entries = np.ascontiguousarray(
            entry_points_m if entry_points_m.ndim == 2 else entry_points_m[None, :], dtype=float
        )
        sc = self.safety.scenario
        safe, min_gap, reward, plan_reward = spap_decision(
            float(state.ego_v),
            float(state.ego_d),
            c.envelope.d_low_m,
            c.envelope.d_high_m,
            self.actions,
            self.actions,
            sc.step_s,
            sc.speed_limit_mps,
            c.limit_m,
            c.first,
            c.last,
            c.rows_stay,
            c.rows_exit,
            c.window.beyond_horizon,
            float(c.s_v_low_mps),
            float(c.s_v_high_mps),
            self.reward_steps,
            entries,
            adapted.entry_is_uncertain,
            adapted.probs,
            adapted.feasible,
            s_known,
        )
        samples = None
        if not s_known:  # S's parameters sampled jointly with the entry points (joint_reward)
            if s_params is None:
                raise ValueError(
                    "S's speed is uncertain: evaluate needs samples of its parameters (s_params)"
                )
            paths = sample_paths(
                float(state.s_d),
                float(state.s_v),
                *s_params,
                sc.desired_speed,
                sc.s_accel_min_mps2,
                sc.step_s,
                self.reward_steps,
            )
            reward, per_sample = expected_reward_joint(
                float(state.ego_v),
                float(state.ego_d),
                plan_reward,
                self.actions,
                self.actions,
                sc.step_s,
                sc.speed_limit_mps,
                c.limit_m,
                self.reward_steps,
                paths,
                entries,
                adapted.entry_is_uncertain,
                adapted.probs,
                adapted.feasible,
                diverge_m,
                gaps_cannot_jump(
                    c.envelope.d_low_m,
                    c.envelope.d_high_m,
                    sc.speed_limit_mps,
                    sc.step_s,
                    c.limit_m,
                ),
            )
            reward = reward / self.reward_steps  # the fused pass's Omega / H
            samples = per_sample / self.reward_steps if self.keep_samples else None
        return Evaluation(self.actions, safe, min_gap, reward, c.window, samples)

    def entries_beyond_m(self, conflict: Conflict) -> float:
        """[m] The entry point past which a sample enters after the reward horizon (only that counts then, for
        every reward model) when S's motion is known; +inf when it is not (each joint sample's own S path)."""
        envelope = conflict.envelope
        return float(envelope.d_low_m[self.reward_steps - 1]) if envelope.is_path else np.inf

    def evaluate_plain(
        self, state: State, adapted: AdaptedPrediction, entry_points_m: np.ndarray, diverge_m: float
    ) -> Evaluation:
        """``evaluate`` with numpy over the (H, A, F) rollouts: every reward model, and each sample's reward
        with ``keep_samples``."""
        safety = self.safety.evaluate(state, adapted, diverge_m)
        if not safety.envelope.is_path:
            raise ValueError(
                "evaluate_plain needs S's motion known (a point box); use evaluate with s_params"
            )
        reward, samples = self._expected_reward(adapted, safety, entry_points_m)
        return Evaluation(
            self.actions,
            safety.safe,
            safety.min_gap_m,
            reward / self.reward_steps,
            safety.window,
            None if samples is None else samples / self.reward_steps,
        )

    def _expected_reward(
        self, adapted: AdaptedPrediction, safety: SafetyResult, entry_points_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(A,) Alg. 3: sum over feasible routes of p'_i times the mean over samples of max_f Q; with
        ``keep_samples`` also (A, N), each sample's sum over routes (its mean over samples is the same
        expectation, summed in another order, so it is kept apart from the planner's own sum).

        A conflict that stays (route 2) or ends at the ramp (route 3) is judged by SafetyEval's last
        unsafe step within the reward horizon (``safety.last_bad_stay`` / ``last_bad_exit``, (A, F)).
        """
        ego: EgoRollouts = safety.ego
        last_bad = (safety.last_bad_stay, safety.last_bad_exit)
        # (A, F) Q: sum of v_E over the reward horizon
        plan_reward = ego.speeds_mps[: self.reward_steps].sum(axis=0)
        free = plan_reward.max(axis=1)  # (A,) no conflict: the best follow-up is unconstrained
        if adapted.entry_is_uncertain:
            starts = np.minimum(
                entry_steps(safety.envelope.d_low_m, entry_points_m), self.reward_steps + 1
            )
        else:  # S is in the lane, may be entering now, or cannot enter: only the samples' shape matters
            starts = np.ones(entry_points_m.shape, dtype=np.intp)
        starts = np.broadcast_to(starts, (len(self.actions), starts.shape[-1]))  # (A, N)
        if self.reward_model is not RewardModel.sampled:
            return self._adaptive_reward(adapted, safety, starts)
        total = np.zeros(len(self.actions))
        per_sample = np.zeros(starts.shape) if self.keep_samples else None
        for route in range(3):
            p = adapted.probs[route]
            if not adapted.feasible[route] or p == 0:
                continue
            if route == 0:
                total += p * free
                values = free[:, None]
            else:
                # A sample (start s) is safe under (a, f) iff its last unsafe step comes before s; what may
                # happen past the horizon is SafetyEval's concern (its terminal check), not the reward's.
                # (A, T + 1)
                table = best_reward_by_start(plan_reward, last_bad[route - 1], self.reward_steps)
                values = np.take_along_axis(table, starts - 1, axis=1)  # (A, N)
                total += p * values.mean(axis=1)  # (A,): the mean over samples
            if per_sample is not None:
                per_sample += p * values
        weight = adapted.probs[adapted.feasible].sum()
        if weight <= 0:
            return free, None if per_sample is None else np.broadcast_to(
                free[:, None], starts.shape
            ).copy()
        return total / weight, None if per_sample is None else per_sample / weight

    def _adaptive_reward(
        self, adapted: AdaptedPrediction, safety: SafetyResult, starts: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(A,) and optionally the per-sample values: ExpectedReward when each sample is revealed only when
        Adapt would reveal it (``reward_model`` adaptive or recourse; docs/reproduction.md).

        Reveals: a route-2/3 sample when S is seen in the ego's lane (its entry step); after it, the plan
        must stay clear of S in the lane (as if it stays while route 2 is feasible: route 3's later exit
        is not a second reveal). A route-1 sample when S is seen outside the lane at the step it would be
        inside had it taken the latest possible entry; after it, the plan is free. With the entry not
        uncertain (S in the lane, or unable to enter), nothing is revealed within the reward horizon.

        - adaptive: each sample's follow-up before its reveal is one that SafetyEval accepts (safe for the
          whole union set); Omega is the p'-weighted mean over samples of each one's best such plan. The
          samples are Alg. 3's, per route: route 1 is one world, each route-2/3 sample another, and each world
          has its own best plan (``tests/reference_spap.py``'s rule: a route-1 world and the route-2/3 sample
          of the same index do not share a follow-up).
        - recourse: one follow-up before the reveal for every sample (it cannot depend on the sample),
          then each sample's best; a follow-up is ruled out if some sample cannot be kept clear after its
          reveal (it need not be safe for the whole union with f held: SafetyEval still judges the action);
          Omega is the best follow-up's p'-weighted mean (a two-stage plan with recourse).
          ``reward_samples`` is then (A, F, N): the sampling check takes the mean before the max.
        """
        ego, reward_steps = safety.ego, self.reward_steps
        horizon = len(safety.envelope.d_low_m) - 1
        n_samples = starts.shape[1]

        def table(reveal: np.ndarray, stop: int) -> np.ndarray:  # (A, F, K)
            return reward_after_reveal(
                ego.speeds_mps,
                ego.positions_m,
                ego.followups,
                safety.s_ahead_m,
                self.safety.scenario.step_s,
                self.safety.scenario.speed_limit_mps,
                safety.limit_m,
                reward_steps,
                reveal.astype(np.int64),
                stop,
            )

        no_switch = ego.speeds_mps[:reward_steps].sum(axis=0)  # (A, F)
        weight = adapted.probs[adapted.feasible].sum()
        # an unsafe action: judged as if
        allowed = safety.pair_ok | ~safety.pair_ok.any(axis=1, keepdims=True)
        worlds: list[
            tuple[float, np.ndarray]
        ] = []  # (p', (A, F, 1 or N)): each route's revealed plans' Q
        if adapted.entry_is_uncertain and weight > 0:
            latest = np.minimum(
                entry_steps(safety.envelope.d_low_m, np.array([adapted.entry_high_m])),
                reward_steps + 1,
            )
            reveal, index = np.unique(starts, return_inverse=True)
            conflict_stop = horizon + 1 if adapted.feasible[1] else safety.exit_at
            entered = np.take_along_axis(
                table(reveal, conflict_stop), index.reshape(starts.shape)[:, None, :], axis=2
            )  # (A, F, N): each sample's column of its reveal step
            route1 = table(latest, 0)[
                :, :, :1
            ]  # (A, F, 1): route 1 is one world, revealed at the latest entry
            worlds = [
                (adapted.probs[route], route1 if route == 0 else entered)
                for route in range(3)
                if adapted.feasible[route] and adapted.probs[route] > 0
            ]
        if not worlds:  # nothing revealed within the reward horizon: each plan's own Q
            worlds, weight = [(1.0, np.repeat(no_switch[:, :, None], n_samples, axis=2))], 1.0
        # each world (route 1, or one route-2/3 sample) its own plan
        if self.reward_model is RewardModel.adaptive:
            best = [
                np.where(allowed[:, :, None], np.maximum(v, no_switch[:, :, None]), -np.inf).max(
                    axis=1
                )
                for _, v in worlds
            ]  # (A, 1 or N): each world's best allowed plan, its own Q if no switch is better
            per_sample = np.broadcast_to(
                sum(p * b for (p, _), b in zip(worlds, best)) / weight,
                (len(self.actions), n_samples),
            )  # (A, N)
            return per_sample.mean(axis=1), np.array(per_sample) if self.keep_samples else None
        values = np.broadcast_to(
            sum(p * v for p, v in worlds) / weight,  # one follow-up f for every world
            (len(self.actions), len(ego.followups), n_samples),
        )  # (A, F, N)
        # (A,): any f that keeps every sample clear after its reveal
        expected = values.mean(axis=2).max(axis=1)
        # no viable follow-up: as if
        expected = np.where(np.isfinite(expected), expected, no_switch.max(axis=1))
        return expected, values if self.keep_samples else None


class SpapPlanner(Planner):
    """SPAP: not told S's aggressiveness. With several surrounding vehicles, SafetyEval and ExpectedReward over
    all of them (``spap.planners.traffic``), each vehicle adapted from its own lane history."""

    requires_prediction = True
    plans_in_traffic = True
    config: SpapPlannerConfig
    config_class = SpapPlannerConfig

    def __init__(self, config: SpapPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self.actions = action_grid(
            scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2, config.accel_step_mps2
        )
        steps = int(round(config.horizon_s / scenario.step_s))
        reward_steps = int(round(config.reward_horizon_s / scenario.step_s))
        self.evaluator = SpapEvaluator(
            scenario,
            self.actions,
            steps,
            config.safety_threshold_m,
            reward_steps,
            reward_model=config.reward_model,
        )
        shape = (len(self.actions),) if config.samples_per_action else ()
        self._uniforms = np.empty((*shape, config.n_samples, 2))  # each step's draws, in place
        # when S's entry is not uncertain, and when every sample enters after the reward horizon
        self._no_entries = np.full(shape + (config.n_samples,), np.nan)
        self._beyond = np.full(shape + (config.n_samples,), np.inf)
        self._speed_uniforms = (
            np.empty((*shape, config.n_samples, 2)) if scenario.s_speed_uncertain else None
        )
        # S's parameters' support when the prediction gives none
        self._scenario_box = SpeedBox.of(scenario)
        if (
            scenario.s_speed_uncertain
            and RewardModel(config.reward_model) is not RewardModel.sampled
        ):
            raise ConfigError(
                "planner.reward_model",
                RewardModel(config.reward_model).value,
                "sampled with an uncertain S speed (scenario=uncertain_speed): the adaptive and "
                "recourse models assume S's motion is known",
            )
        if scenario.vehicles > 1:
            _check_traffic(config, scenario)
            # each step's draws per vehicle (rows: an action's, or one shared): the entry point's two uniforms
            # and the route's one; the entry points drawn from them
            rows = len(self.actions) if config.samples_per_action else 1
            self._traffic_uniforms = np.empty((scenario.vehicles, rows, config.n_samples, 3))
            self._traffic_entries = np.empty((scenario.vehicles, rows, config.n_samples))
            self._route_edges = np.zeros((scenario.vehicles, 3))

    def _reset(self, context: EpisodeContext) -> None:
        self.trackers = vehicle_trackers(context.vehicle_predictions)
        self.tracker = self.trackers[0]  # S's
        self.rng = episode_rng(context.seed, context.episode, PLANNER_STREAM)
        if context.predictions:  # several vehicles: a sampling stream per vehicle
            self.rngs = [self.rng] + [
                np.random.default_rng(
                    np.random.SeedSequence([context.seed, context.episode, PLANNER_STREAM, j])
                )
                for j in range(2, len(context.predictions) + 1)
            ]
        # S's sampled parameters (a stream of its own: made only when S's speed is uncertain)
        self.speed_rng = (
            None
            if self._speed_uniforms is None
            else episode_rng(context.seed, context.episode, PLANNER_SPEED_STREAM)
        )
        # the last chosen action [m/s^2] (the comfort term's reference)
        self.previous_accel: float | None = None

    def _plan(self, state: State) -> float:
        if state.others:
            return self._plan_in_traffic(state)
        adapted = self.tracker.update(state)
        diverge_m = self.tracker.prediction.diverge_m
        conflict = self.evaluator.safety.conflict(state, adapted, diverge_m)
        uncertain = adapted.entry_is_uncertain
        beyond_m = self.evaluator.entries_beyond_m(conflict) if uncertain else 0.0
        if uncertain and self.tracker.lowest_entry_m(adapted) <= beyond_m:
            uniforms = self.rng.random(out=self._uniforms)
            entries = self.tracker.sample_entry_points(adapted, uniforms, beyond_m)
        else:  # the samples' values do not count (only their shape, or that all enter after the reward
            # horizon): the stream moves on as if drawn
            skip_uniforms(self.rng, self._uniforms.size)
            entries = self._beyond if uncertain else self._no_entries
        result = self.evaluator.evaluate(
            state, adapted, entries, diverge_m, self._speed_samples(adapted), conflict
        )
        return self._choose(result, adapted)

    def _choose(
        self,
        result: Evaluation,
        adapted: AdaptedPrediction,
        traffic: tuple[tuple[AdaptedPrediction, ConflictWindow], ...] = (),
    ) -> float:
        """Alg. 1's choice from ``result`` [m/s^2], counted if it falls back and recorded with S's adapted
        prediction (and, in traffic, each further vehicle's with its window)."""
        index, fallback = choose_action(result, self.config, self.previous_accel)
        self.fallback_steps += fallback
        self.last_decision = Diagnostics(
            adapted=adapted, evaluation=result, index=index, fallback=fallback, traffic=traffic
        )
        self.previous_accel = float(result.actions[index])
        return self.previous_accel

    def _plan_in_traffic(self, state: State) -> float:
        """Alg. 1 against every surrounding vehicle (``spap.planners.traffic``), in compiled passes
        (``spap.planners.fused_traffic``)."""
        views, adapted = adapt_every_vehicle(self.trackers, state)
        steps = self.evaluator.reward_steps
        safety = compiled_traffic_safety(
            self.evaluator.safety, state, views, adapted, self.tracker.prediction.diverge_m
        )
        conflicts = safety.conflicts
        n_k = len(adapted)
        drawn = np.zeros(n_k, dtype=bool)
        uncertain = [a.entry_is_uncertain for a in adapted]
        draws_per_vehicle = self._traffic_uniforms[0].size
        # the entry point past which each vehicle's sample enters after the reward horizon
        beyond = conflicts.paths_m[:, steps - 1].tolist()
        for k, (tracker, a, rng) in enumerate(zip(self.trackers, adapted, self.rngs)):
            if not draws_count(tracker, a, safety.unsafe_routes[k], beyond[k]):
                skip_uniforms(rng, draws_per_vehicle)  # the stream moves on as if drawn
                continue
            drawn[k] = True
            uniforms = rng.random(out=self._traffic_uniforms[k])
            edges = route_edges(a)  # some route has weight: its draws count
            assert edges is not None
            self._route_edges[k] = edges
            if uncertain[k]:
                self._traffic_entries[k] = tracker.sample_entry_points(
                    a, uniforms[..., :2], beyond[k]
                )
        reward, per_sample = traffic_rewards(
            safety.plan_reward,
            safety.last_bad,
            drawn,
            self._traffic_uniforms[:n_k],
            self._route_edges[:n_k],
            np.array(uncertain),
            self._traffic_entries[:n_k],
            conflicts.paths_m,
            steps,
        )
        result = Evaluation(
            self.actions,
            safety.safe,
            safety.min_gap_m,
            reward / steps,
            conflicts.windows[0],
            per_sample / steps if self.evaluator.keep_samples else None,
        )
        return self._choose(result, adapted[0], tuple(zip(adapted[1:], conflicts.windows[1:])))

    def _speed_samples(self, adapted: AdaptedPrediction) -> tuple[np.ndarray, np.ndarray] | None:
        """(rows, N) speed gains [1/s] and maximum accelerations [m/s^2] of S for this step's samples, uniform over
        the adapted box (drawn every step when S's speed is uncertain, so later draws never depend on use)."""
        if self._speed_uniforms is None or self.speed_rng is None:
            return None
        u = self.speed_rng.random(out=self._speed_uniforms).reshape(-1, self.config.n_samples, 2)
        box = adapted.s_box if adapted.s_box is not None else self._scenario_box
        gains = box.gain_low_per_s + u[..., 0] * (box.gain_high_per_s - box.gain_low_per_s)
        accel_maxs = box.accel_max_low_mps2 + u[..., 1] * (
            box.accel_max_high_mps2 - box.accel_max_low_mps2
        )
        return gains, accel_maxs


def skip_uniforms(rng: np.random.Generator, count: int) -> None:
    """Move ``rng`` on as if ``count`` uniforms had been drawn (``Generator.random`` takes one 64-bit output of
    the bit generator per double), so that a step's draws are made every step whether they are used or not."""
    bit_generator = rng.bit_generator
    if isinstance(bit_generator, np.random.PCG64):  # ``default_rng``'s: a jump, without drawing
        bit_generator.advance(count)
    else:
        rng.random(count)


def _check_traffic(config: SpapPlannerConfig, scenario: ScenarioConfig) -> None:
    """What SPAP plans with in traffic: the sampled reward model, each vehicle's motion known."""
    require(
        RewardModel(config.reward_model) is RewardModel.sampled,
        "planner.reward_model",
        RewardModel(config.reward_model).value,
        f"sampled with scenario.vehicles={scenario.vehicles} (the adaptive and recourse models reveal one "
        "vehicle's samples)",
    )
    require(
        not scenario.s_speed_uncertain,
        "scenario.vehicles",
        scenario.vehicles,
        "1 for SPAP with an uncertain S speed (scenario=uncertain_speed): its joint samples of S's "
        "parameters are of one vehicle",
    )


class SpapAggPlanner(SpapPlanner):
    """SPAP+agg: told S's aggressiveness q_a, which narrows the lane-change gap support."""

    requires_aggressiveness = True


def safe_phi(
    expected_reward: np.ndarray, min_gap_m: np.ndarray, safe: np.ndarray, config: SpapPlannerConfig
) -> np.ndarray:
    """(..., A) phi(Omega, delta_d) of Alg. 1 for the safe actions, -inf for the others."""
    phi = expected_reward + config.gap_weight_per_s * np.minimum(min_gap_m, config.gap_cap_m)
    return np.where(safe, phi, -np.inf)


def last_argmax(values: np.ndarray) -> np.ndarray:
    """(...) index of the last maximum along the last axis: Alg. 1's ">=" keeps the larger action on ties."""
    flipped = np.argmax(values[..., ::-1], axis=-1)
    index: np.ndarray = values.shape[-1] - 1 - flipped
    return index


def choose_action(
    result: Evaluation, config: SpapPlannerConfig, previous_accel: float | None = None
) -> tuple[int, bool]:
    """Alg. 1: index of the chosen action and whether it was the no-safe-action fallback. With our comfort term
    (``comfort_weight_s`` > 0, off by default), phi also pays for the change from ``previous_accel``. Compiled
    (``fused.best_safe_action``; ``safe_phi`` and ``last_argmax`` are its numpy reference)."""
    index = best_safe_action(
        result.expected_reward,
        result.min_gap_m,
        result.safe,
        config.gap_weight_per_s,
        config.gap_cap_m,
        config.comfort_weight_s,
        result.actions,
        np.nan if previous_accel is None else previous_accel,
    )
    if index < 0:  # no action is safe
        return safest_action(result.min_gap_m), True
    return index, False
