"""The contracts a published result rests on, pinned at their edges: Eq. 6 and SafetyEval at the exact
threshold, the episode draw of a (seed, episode), and the intervals around their estimates."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binomtest
from scipy.stats import sem as standard_error
from scipy.stats import t as t_distribution

from spap.config.schema import AggressivenessConfig, ScenarioConfig
from spap.planners.rollout import action_grid
from spap.planners.safety import ROUNDING_MARGIN_M, SafetyEvaluator
from spap.planners.spap import SpapEvaluator
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.spec import EpisodeSpec, sample_episode
from spap.scenario.state import State
from spap.sweep.outputs import summarise
from spap.sweep.stats import mean_interval, paired_columns, wilson_interval

SCENARIO = ScenarioConfig()
D_M = SCENARIO.min_gap_m  # [m] d_m


def _state(gap_m: float, s_lane: int = 2) -> State:
    return State(
        step=0,
        ego_d=0.0,
        ego_v=25.0,
        ego_lane=2,
        s_d=gap_m,
        s_v=25.0,
        s_lane=s_lane,
        s_indicating_right=True,
    )


# ---------------------------------------------------------------------------------------------- Eq. 6
@pytest.mark.parametrize("gap_m", [D_M, -D_M, D_M + 1e-9])
def test_a_gap_of_exactly_d_m_in_the_ego_lane_is_safe(gap_m: float) -> None:
    assert not _state(gap_m).is_unsafe(D_M)


@pytest.mark.parametrize("gap_m", [np.nextafter(D_M, 0.0), -np.nextafter(D_M, 0.0), 0.0, 3.0])
def test_a_gap_below_d_m_in_the_ego_lane_is_unsafe(gap_m: float) -> None:
    assert _state(gap_m).is_unsafe(D_M)


def test_any_gap_in_another_lane_is_safe() -> None:
    assert not any(_state(0.0, s_lane=lane).is_unsafe(D_M) for lane in (0, 1, 3))


@pytest.mark.parametrize("gap_m", [12.5, -7.0])
def test_the_gap_is_d_s_minus_d_e_positive_with_s_ahead(gap_m: float) -> None:
    """``State.gap_m``, what recordings plot and a plugin planner reads: d_S - d_E."""
    state = _state(0.0)._replace(ego_d=100.0, s_d=100.0 + gap_m)
    assert state.gap_m == pytest.approx(gap_m, abs=1e-12)


# -------------------------------------------------------------------------------- SafetyEval's threshold
ACTIONS = action_grid(-6.0, 2.0, 2.0)
STEPS = 30
DIVERGE_M = 10_000.0  # [m] no ramp within reach: route 2's conflict decides
# S in lane 1 just ahead, certain to move into the ego's lane at a known point and stay there (route 2)
BOUNDARY_STATE = State(
    step=5,
    ego_d=100.0,
    ego_v=22.0,
    ego_lane=2,
    s_d=118.0,
    s_v=20.0,
    s_lane=1,
    s_indicating_right=True,
)
ROUTE_2 = AdaptedPrediction(
    probs=np.array([0.0, 1.0, 0.0]),
    feasible=np.array([False, True, False]),
    in_ego_lane=False,
    entry_low_m=140.0,
    entry_high_m=140.0,
    consistent=True,
    first_change_m=118.0,
    previous_s_d_m=116.0,
)


def _safety(threshold_m: float) -> tuple[np.ndarray, np.ndarray]:
    result = SafetyEvaluator(SCENARIO, ACTIONS, STEPS, threshold_m).evaluate(
        BOUNDARY_STATE, ROUTE_2, DIVERGE_M
    )
    return result.safe, result.min_gap_m


def _spap_safety(threshold_m: float) -> tuple[np.ndarray, np.ndarray]:
    entries = np.full((len(ACTIONS), 4), 140.0)
    result = SpapEvaluator(SCENARIO, ACTIONS, STEPS, threshold_m, 12).evaluate(
        BOUNDARY_STATE, ROUTE_2, entries, DIVERGE_M
    )
    return result.safe, result.min_gap_m


def _threshold_whose_limit_is(clearance_m: float) -> float:
    """The threshold delta_d_s whose limit (delta_d_s plus the rounding margin) is exactly ``clearance_m``."""
    threshold = clearance_m - ROUNDING_MARGIN_M
    for _ in range(10_000):
        limit = threshold + ROUNDING_MARGIN_M
        if limit == clearance_m:
            return threshold
        threshold = np.nextafter(threshold, math.inf if limit < clearance_m else -math.inf)
    raise AssertionError(f"no threshold gives the limit {clearance_m!r}")


@pytest.mark.parametrize(
    "evaluate", [_safety, _spap_safety], ids=["SafetyEvaluator", "SPAP's fused pass"]
)
def test_a_clearance_exactly_at_the_threshold_is_unsafe(evaluate) -> None:  # type: ignore[no-untyped-def]
    """Alg. 2: unsafe iff MinGap <= delta_d_s (plus a rounding margin of 1e-9 m, never minus)."""
    safe, min_gap = evaluate(D_M)
    action = int(np.flatnonzero(safe & (min_gap < 100.0))[0])
    clearance = float(min_gap[action])  # the best follow-up's smallest gap over the union set
    assert not evaluate(clearance)[0][action]  # MinGap == delta_d_s: unsafe
    assert not evaluate(_threshold_whose_limit_is(clearance))[0][
        action
    ]  # == the limit itself: unsafe
    assert evaluate(clearance - 2 * ROUNDING_MARGIN_M)[0][
        action
    ]  # just below: safe, with the same MinGap
    np.testing.assert_array_equal(evaluate(clearance - 2 * ROUNDING_MARGIN_M)[1][action], clearance)


# ---------------------------------------------------------------------------------------- the episode draw
# Episode K of seed S is a public contract: every published run used these draws (default scenario, q_a ~ U[-1, 1]).
GOLDEN = [
    EpisodeSpec(
        seed=0,
        episode=0,
        route_probs=(0.3954619895429785, 0.5930180594914136, 0.011519950965607978),
        route=1,
        q_a=0.6265404784005448,
        lc_gaps_m=(48.85700436954626, 42.73460833933542),
        lc0_m=147.18124957327115,
        ego_d0_m=100.0,
        ego_v0_mps=25.458993121967996,
        s_d0_m=147.18124957327115,
        s_v0_mps=24.35072423787768,
        s_speed_gain_per_s=0.5,
        s_accel_max_mps2=2.0,
    ),
    EpisodeSpec(
        seed=0,
        episode=1,
        route_probs=(0.6121063750860782, 0.2186148800950075, 0.1692787448189143),
        route=3,
        q_a=-0.8827696797012912,
        lc_gaps_m=(57.96955910151098, 68.99778915296265),
        lc0_m=156.28615366805752,
        ego_d0_m=100.0,
        ego_v0_mps=24.000616480714303,
        s_d0_m=156.28615366805752,
        s_v0_mps=21.187666612577356,
        s_speed_gain_per_s=0.5,
        s_accel_max_mps2=2.0,
    ),
    EpisodeSpec(
        seed=0,
        episode=9999,
        route_probs=(0.42455261032866787, 0.5745466944482561, 0.0009006952230760785),
        route=1,
        q_a=0.9758747981807188,
        lc_gaps_m=(29.969828198924613, 40.403380572326114),
        lc0_m=165.70292774103297,
        ego_d0_m=100.0,
        ego_v0_mps=25.212546364542128,
        s_d0_m=165.70292774103297,
        s_v0_mps=22.349875313446,
        s_speed_gain_per_s=0.5,
        s_accel_max_mps2=2.0,
    ),
    EpisodeSpec(
        seed=7,
        episode=123,
        route_probs=(0.2309113636201784, 0.6591059873545816, 0.1099826490252399),
        route=2,
        q_a=-0.43295284444322046,
        lc_gaps_m=(48.239560829560006, 63.608464997638585),
        lc0_m=154.85840562804165,
        ego_d0_m=100.0,
        ego_v0_mps=24.73922701416945,
        s_d0_m=154.85840562804165,
        s_v0_mps=24.889560174823835,
        s_speed_gain_per_s=0.5,
        s_accel_max_mps2=2.0,
    ),
]


@pytest.mark.parametrize(
    "golden", GOLDEN, ids=[f"seed {g.seed} episode {g.episode}" for g in GOLDEN]
)
def test_episode_k_of_seed_s_is_the_episode_every_published_run_used(golden: EpisodeSpec) -> None:
    assert sample_episode(golden.seed, golden.episode, SCENARIO, AggressivenessConfig()) == golden


# ------------------------------------------------------------------------------------------- intervals
@settings(max_examples=300)
@given(st.integers(1, 20_000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_a_wilson_interval_holds_its_rate(case: tuple[int, int]) -> None:
    successes, trials = case
    low, high = wilson_interval(successes, trials)
    assert 0.0 <= low <= successes / trials <= high <= 1.0
    assert (low == 0.0) == (successes == 0) and (high == 1.0) == (successes == trials)


@settings(max_examples=100)
@given(st.lists(st.floats(0.0, 30.0), min_size=2, max_size=50))
def test_a_t_interval_holds_its_mean(values: list[float]) -> None:
    low, high = mean_interval(np.array(values))
    mean = float(np.mean(values))
    assert low <= mean + 1e-9 and mean - 1e-9 <= high and high - low >= 0.0


@settings(max_examples=60)
@given(
    st.lists(
        st.tuples(st.booleans(), st.floats(0.0, 30.0), st.floats(0.0, 30.0)),
        min_size=2,
        max_size=40,
    )
)
def test_a_summary_holds_each_estimate_inside_its_interval(
    rows: list[tuple[bool, float, float]],
) -> None:
    episodes = pd.DataFrame(
        {
            "episode": range(len(rows)),
            "planner": "SPAP",
            "safe": [r[0] for r in rows],
            "average_speed": [r[1] for r in rows],
            "final_speed": [r[2] for r in rows],
            "plan_time_mean_s": 0.001,
            "plan_time_max_s": 0.002,
        }
    )
    row = summarise(episodes).iloc[0]
    assert row["safety_rate"] == sum(r[0] for r in rows) / len(rows)
    for metric in ("safety_rate", "average_speed", "final_speed"):
        assert (
            row[f"{metric}_ci_low"] <= row[metric] + 1e-9
            and row[metric] - 1e-9 <= row[f"{metric}_ci_high"]
        )


@settings(max_examples=200)
@given(
    st.integers(1, 20_000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
    st.sampled_from([0.8, 0.9, 0.95, 0.99]),
)
def test_the_wilson_interval_is_scipys(case: tuple[int, int], confidence: float) -> None:
    """The interval Table I prints is the Wilson score interval (scipy's, an independent implementation)."""
    successes, trials = case
    expected = binomtest(successes, trials).proportion_ci(confidence, method="wilson")
    low, high = wilson_interval(successes, trials, confidence)
    assert low == pytest.approx(expected.low, abs=1e-12)
    assert high == pytest.approx(expected.high, abs=1e-12)


def test_an_interval_over_no_trials_or_one_value_is_undefined() -> None:
    assert all(np.isnan(wilson_interval(0, 0)))
    assert all(np.isnan(mean_interval(np.array([27.0]))))
    assert all(np.isfinite(mean_interval(np.array([27.0, 28.0]))))


@settings(max_examples=100)
@given(
    st.lists(st.floats(0.0, 30.0), min_size=2, max_size=50).filter(lambda v: np.std(v) > 1e-6),
    st.sampled_from([0.9, 0.95, 0.99]),
)
def test_the_t_interval_is_scipys(values: list[float], confidence: float) -> None:
    data = np.array(values)
    expected = t_distribution.interval(
        confidence, data.size - 1, loc=data.mean(), scale=standard_error(data)
    )
    assert mean_interval(data, confidence) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_paired_columns_give_each_metrics_difference_and_interval() -> None:
    ours = pd.DataFrame({"average_speed": [27.0, 28.0, 29.0], "final_speed": [28.0, 28.0, 31.0]})
    theirs = pd.DataFrame({"average_speed": [26.0, 26.5, 27.5], "final_speed": [28.0, 29.0, 29.0]})
    columns = paired_columns(ours, theirs)
    for metric in ("average_speed", "final_speed"):
        diff = ours[metric] - theirs[metric]
        low, high = mean_interval(diff.to_numpy())
        assert columns[f"{metric}_diff"] == pytest.approx(diff.mean())
        assert (columns[f"{metric}_diff_ci_low"], columns[f"{metric}_diff_ci_high"]) == (low, high)
    assert len(columns) == 6


# ------------------------------------------------------------------------------- the draw, other scenarios
BOXES = {
    "gain and a_max": {"s_speed_gain_box_per_s": [0.2, 1.0], "s_accel_max_box_mps2": [1.0, 3.0]},
    "gain only": {"s_speed_gain_box_per_s": [0.2, 1.0]},
    "a_max only": {"s_accel_max_box_mps2": [1.0, 3.0]},
}


@pytest.mark.parametrize("box", list(BOXES))
def test_a_box_of_s_speed_parameters_draws_them_from_their_own_stream(box: str) -> None:
    """With either box set, S's gain and a_max are drawn inside their ranges; every other draw is the
    default scenario's (the box's stream is its own)."""
    scenario = dataclasses.replace(SCENARIO, **BOXES[box])
    gains, accels = set(), set()
    for episode in range(40):
        fixed = sample_episode(0, episode, SCENARIO, AggressivenessConfig())
        boxed = sample_episode(0, episode, scenario, AggressivenessConfig())
        assert (
            dataclasses.replace(
                boxed,
                s_speed_gain_per_s=fixed.s_speed_gain_per_s,
                s_accel_max_mps2=fixed.s_accel_max_mps2,
            )
            == fixed
        )
        low, high = scenario.s_speed_gain_range_per_s
        assert low <= boxed.s_speed_gain_per_s <= high
        low, high = scenario.s_accel_max_range_mps2
        assert low <= boxed.s_accel_max_mps2 <= high
        gains.add(boxed.s_speed_gain_per_s)
        accels.add(boxed.s_accel_max_mps2)
    # a parameter with a box varies; one without stays the scenario's
    assert (len(gains) > 1) == ("s_speed_gain_box_per_s" in BOXES[box])
    assert (len(accels) > 1) == ("s_accel_max_box_mps2" in BOXES[box])


def test_the_first_lane_change_point_is_s_start_plus_its_offset() -> None:
    scenario = dataclasses.replace(SCENARIO, lc0_offset_m=7.5)
    spec = sample_episode(3, 11, scenario, AggressivenessConfig())
    assert spec.lc0_m == pytest.approx(spec.s_d0_m + 7.5)


# ---------------------------------------------------------------------------------------------- summaries
def _episodes(planner: str, n: int, **columns: list) -> pd.DataFrame:  # type: ignore[type-arg]
    base = {
        "episode": range(n),
        "planner": planner,
        "safe": True,
        "average_speed": 27.0,
        "final_speed": 28.0,
        "plan_time_mean_s": 0.001,
        "plan_time_max_s": 0.002,
    }
    return pd.DataFrame({**base, **columns})


def test_a_summary_keeps_the_planners_in_the_order_they_ran_one_row_each() -> None:
    episodes = pd.concat([_episodes("SPAP", 3), _episodes("IDM1", 2), _episodes("MPC", 2)])
    failures = pd.DataFrame(
        {"episode": [5, 6, 0, 1], "planner": ["MPC", "MPC", "Zeta", "Alpha"]}
    )  # two planners whose every episode failed, not in alphabetical order
    summary = summarise(episodes, failures)
    assert list(summary["planner"]) == ["SPAP", "IDM1", "MPC", "Zeta", "Alpha"]
    assert list(summary["failed_episodes"]) == [0, 0, 2, 1, 1]
    assert list(summary["episodes"]) == [3, 2, 2, 0, 0]


def test_a_summary_counts_the_episodes_that_bent_an_assumption() -> None:
    episodes = _episodes(
        "SPAP",
        5,
        accel_clipped_steps=[0, 3, 0, 1, 0],
        prediction_conservative=[True, False, True, True, False],
    )
    row = summarise(episodes).iloc[0]
    assert row["accel_clipped_episodes"] == 2
    assert row["unconservative_prediction_episodes"] == 2
