"""Table II's sampling check: each sample's reward, and the choices a planner with fewer samples would make."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings

from spap.config.planners import SpapPlannerConfig
from spap.experiments import sampling
from spap.planners.safety import ConflictWindow
from spap.planners.spap import Evaluation, SpapEvaluator, choose_action
from tests.conftest import typed
from tests.test_spap import ACTIONS, DIVERGE_M, REWARD_STEPS, SCENARIO, STEPS, decision_inputs

CONFIG = SpapPlannerConfig(
    _target_="spap.planners.spap.SpapPlanner",
    name="spap",
    display_name="SPAP",
    safety_threshold_m=SCENARIO.min_gap_m,
)


@settings(max_examples=80)
@given(decision_inputs())
def test_kept_samples_average_to_the_expected_reward(inputs) -> None:  # type: ignore[no-untyped-def]
    """The check's per-sample rewards are the planner's: their mean over samples is Omega, and keeping
    them changes nothing the planner computes."""
    state, adapted, entries = inputs
    plain = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS)
    kept = SpapEvaluator(
        SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS, keep_samples=True
    )
    a, b = (
        plain.evaluate(state, adapted, entries, DIVERGE_M),
        kept.evaluate(state, adapted, entries, DIVERGE_M),
    )
    assert a.reward_samples is None and b.reward_samples is not None
    assert b.reward_samples.shape == (len(ACTIONS), entries.shape[-1])
    np.testing.assert_array_equal(a.expected_reward, b.expected_reward)
    np.testing.assert_allclose(b.reward_samples.mean(axis=1), b.expected_reward, atol=1e-9)


def _evaluation(samples: np.ndarray) -> Evaluation:
    """Three actions, all safe, equal gaps: the choice is decided by Omega alone."""
    actions = np.array([-1.0, 0.0, 1.0])
    return Evaluation(
        actions,
        np.ones(3, bool),
        np.full(3, 30.0),
        samples.mean(axis=1),
        ConflictWindow.none(10),
        samples,
    )


def test_a_draw_that_cannot_matter_never_changes_the_choice() -> None:
    # every sample the same per action
    samples = np.repeat(np.array([[20.0], [20.5], [20.2]]), 500, axis=1)
    evaluation = _evaluation(samples)
    reference = choose_action(evaluation, CONFIG)[0]
    chosen = sampling.resampled_choices(evaluation, CONFIG, 10, 50, np.random.default_rng(0))
    assert reference == 1 and (chosen == reference).all()
    effects = sampling.decision_effects(
        evaluation, reference, CONFIG, [10], 50, np.random.default_rng(0)
    )
    assert not effects["draw_dependent"] and effects[10] == (0.0, 0.0)


def test_fewer_samples_change_more_choices_when_noise_beats_the_margin() -> None:
    rng = np.random.default_rng(1)
    noise = rng.choice([0.0, 2.0], size=1000)  # a sample either lets the ego pass or not
    samples = np.vstack([20.0 + noise, 20.02 + noise, 20.04 + noise]) + rng.normal(
        0, 0.5, (3, 1000)
    )
    evaluation = _evaluation(samples)
    reference = choose_action(evaluation, CONFIG)[0]
    changed = [
        sampling.decision_effects(
            evaluation, reference, CONFIG, [n], 400, np.random.default_rng(2)
        )[n][0]
        for n in (5, 50, 1000)
    ]
    assert changed[0] > changed[1] > changed[2] and changed[0] > 0.3


def test_one_shared_sample_set_cancels_noise_common_to_all_actions() -> None:
    """samples_per_action=false: every action sees the same samples, so a reward that differs between
    actions by a constant on every sample is ranked right from any subset; per action it is not."""
    noise = np.random.default_rng(3).normal(0, 1.0, 1000)
    evaluation = _evaluation(np.vstack([20.0 + noise, 20.01 + noise, 20.02 + noise]))
    reference = choose_action(evaluation, CONFIG)[0]
    shared = SpapPlannerConfig(**{**CONFIG.__dict__, "samples_per_action": False})
    rng = np.random.default_rng(4)
    assert (sampling.resampled_choices(evaluation, shared, 10, 200, rng) == reference).all()
    assert (sampling.resampled_choices(evaluation, CONFIG, 10, 200, rng) != reference).mean() > 0.3


def test_check_is_deterministic_and_reports_every_n_samples() -> None:
    cfg = typed(overrides=["planner=spap", "scenario.route_probs=[0.4,0.4,0.2]"])
    first, second = (sampling.measure(cfg, 2, [5, 20], 200, 8, "kinematic") for _ in range(2))
    pd.testing.assert_frame_equal(first, second)
    assert list(first.columns) == sampling.COLUMNS and list(first["n_samples"]) == [5, 20]
    assert (first["decisions"] == 2 * cfg.scenario.n_steps).all() and (
        first["reference_samples"] == 200
    ).all()
    for column in ("draw_dependent_share", "choice_changed_share"):
        assert first[column].between(0, 1).all()
    assert first["omega_noise_sd_mps"].iloc[0] >= first["omega_noise_sd_mps"].iloc[1]


def test_the_check_keeps_the_joint_samples_when_s_speed_is_uncertain() -> None:
    """Under scenario=uncertain_speed each kept sample is a joint draw (entry point and S's parameters; their mean
    is Omega: tests/test_uncertain_speed.py), and S's parameters make the draw matter in more decisions than the
    entry alone."""
    default = typed(
        overrides=[
            "planner=spap",
            "scenario.route_probs=[0.4,0.4,0.2]",
            "planner.reward_horizon_s=3",
        ]
    )
    uncertain = typed(
        overrides=[
            "planner=spap",
            "scenario.route_probs=[0.4,0.4,0.2]",
            "planner.reward_horizon_s=3",
            "scenario=uncertain_speed",
        ]
    )
    known, joint = (
        sampling.measure(cfg, 4, [10, 50], 200, 8, "kinematic") for cfg in (default, uncertain)
    )
    assert (joint["decisions"] == 4 * uncertain.scenario.n_steps).all()
    assert joint["draw_dependent_share"].iloc[0] > known["draw_dependent_share"].iloc[0]
