"""The worst-case greedy planner: the largest action SafetyEval judges safe (checked against the plain reference)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from spap.planners.greedy import greedy_action
from spap.planners.spap import SpapEvaluator, choose_action
from tests.conftest import typed
from tests.test_spap import (
    ACTIONS,
    DIVERGE_M,
    REWARD_STEPS,
    SCENARIO,
    STEPS,
    decision_inputs,
    reference_decision,
)


@settings(max_examples=100)
@given(decision_inputs())
def test_greedy_takes_the_largest_action_the_reference_judges_safe(inputs) -> None:  # type: ignore[no-untyped-def]
    state, adapted, entries = inputs
    safe, min_gap, _ = reference_decision(state, adapted, entries)
    index, fallback = greedy_action(np.asarray(safe), np.asarray(min_gap))
    if any(safe):
        assert not fallback and safe[index] and not any(safe[index + 1 :])
        spap = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS).evaluate(
            state, adapted, entries, DIVERGE_M
        )
        spap_index, _ = choose_action(spap, typed(overrides=["planner=spap"]).planner)
        assert ACTIONS[index] >= ACTIONS[spap_index]  # SPAP picks among the same safe actions
    else:
        assert fallback and min_gap[index] == max(min_gap)


def test_no_safe_action_falls_back_to_the_largest_min_gap() -> None:
    index, fallback = greedy_action(np.array([False, False, False]), np.array([1.0, 7.0, 3.0]))
    assert (index, fallback) == (1, True)
