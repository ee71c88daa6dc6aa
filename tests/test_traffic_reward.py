"""SPAP's ExpectedReward in traffic (``spap.planners.traffic``) against Alg. 3 and a plain reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from spap.planners.spap import SpapEvaluator
from spap.planners.traffic import best_rewards, joint_expected_reward, sample_starts, sampled_routes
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
def test_the_joint_reward_of_one_vehicle_is_alg3s_route_by_route(inputs) -> None:  # type: ignore[no-untyped-def]
    """With one vehicle, every sample on route r gives the mean over the entry samples of Alg. 3's Q on route
    r; weighting those by p' over the feasible routes is the reference's exact ExpectedReward."""
    state, adapted, entries = inputs
    evaluator = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS)
    ego = evaluator.safety.rollouts(state.ego_v)
    result = evaluator.safety.evaluate(state, adapted, DIVERGE_M, ego)
    uncertain = entries if adapted.entry_is_uncertain else None
    starts = sample_starts(result, uncertain, entries.shape[-1], REWARD_STEPS)
    by_route = [
        joint_expected_reward(ego, [result], [np.full(starts.shape, r)], [starts], REWARD_STEPS)[0]
        for r in range(3)
    ]
    weights = np.where(adapted.feasible, adapted.probs, 0.0)
    if weights.sum() > 0:
        got = sum(w * v for w, v in zip(weights, by_route)) / weights.sum()
    else:  # no feasible route with weight: no conflict
        got = by_route[0]
    *_, expected = reference_decision(state, adapted, entries)
    np.testing.assert_allclose(got / REWARD_STEPS, expected, atol=1e-6)


@st.composite
def joint_samples(draw):  # type: ignore[no-untyped-def]
    k, a, f, n = (draw(st.integers(1, m)) for m in (3, 3, 5, 4))
    steps = 6
    ints = st.integers(-1, steps)
    plan_reward = draw(
        hnp.arrays(float, (a, f), elements=st.sampled_from([10.0, 11.0, 12.5, 14.0]))
    )
    last_bad = draw(hnp.arrays(np.int64, (k, 2, a, f), elements=ints))
    routes = draw(hnp.arrays(np.int64, (k, a, n), elements=st.integers(0, 2)))
    starts = draw(hnp.arrays(np.int64, (k, a, n), elements=st.integers(1, steps + 1)))
    return plan_reward, last_bad, routes, starts


@settings(max_examples=200)
@given(joint_samples())
def test_each_samples_q_is_the_best_follow_up_clear_of_every_vehicle_it_puts_in_the_lane(
    samples,  # type: ignore[no-untyped-def]
) -> None:
    """A sample's Q: the largest plan reward over follow-ups whose last unsafe step against each vehicle on
    route 2 or 3 comes before that vehicle's start; the action's least reward when none is clear."""
    plan_reward, last_bad, routes, starts = samples
    order = np.argsort(-plan_reward, axis=1, kind="stable")
    got = best_rewards(plan_reward, order, last_bad, routes, starts)
    k, a_count, n_count = routes.shape
    for a in range(a_count):
        for n in range(n_count):
            clear = np.ones(plan_reward.shape[1], dtype=bool)
            for j in range(k):
                route = routes[j, a, n]
                if route > 0:
                    clear &= last_bad[j, route - 1, a] < starts[j, a, n]
            expected = plan_reward[a][clear].max() if clear.any() else plan_reward[a].min()
            assert got[a, n] == expected


def test_sampled_routes_follow_the_adapted_probabilities_over_feasible_routes() -> None:
    """Route frequencies within 4 binomial standard errors of p' renormalised over the feasible routes; none
    feasible with weight: every sample on route 1 (no conflict)."""
    from types import SimpleNamespace

    u = np.random.default_rng(0).random(200_000)
    adapted = SimpleNamespace(
        probs=np.array([0.5, 0.3, 0.2]), feasible=np.array([True, False, True])
    )
    counts = np.bincount(sampled_routes(adapted, u), minlength=3) / u.size  # type: ignore[arg-type]
    expected = np.array([0.5, 0.0, 0.2]) / 0.7
    se = np.sqrt(expected * (1 - expected) / u.size)
    assert np.all(np.abs(counts - expected) <= 4 * se + 1e-12)
    none = SimpleNamespace(probs=np.array([0.0, 0.6, 0.4]), feasible=np.array([True, False, False]))
    assert not sampled_routes(none, u[:100]).any()  # type: ignore[arg-type]
