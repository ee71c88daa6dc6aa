"""SafetyEval's check that a conflict lasting past the horizon can only get safer, at its boundaries:
the gap at the horizon's end must be above the threshold (exactly the threshold is unsafe, as Eq. 6's
strict ``< d_m``), and an ego behind S may be exactly as fast as S's slowest, ahead exactly as slow as
its fastest (the gap then cannot shrink)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from spap.config.schema import ScenarioConfig
from spap.planners.rollout import action_grid
from spap.planners.safety import ConflictWindow, SafetyEvaluator
from spap.prediction.adapt import AdaptedPrediction, PredictionTracker
from spap.prediction.gaps import GapDistribution
from spap.prediction.model import Prediction
from spap.scenario.speed_box import SpeedBox
from spap.scenario.state import State

LIMIT_M = 10.0  # [m] the threshold (with its rounding margin, as the evaluator passes it)
S_V_LOW, S_V_HIGH = 20.0, 24.0  # [m/s] S's slowest and fastest speed at the horizon's end
FOLLOWUPS = np.array(
    [-2.0, 0.0, 2.0]
)  # [m/s^2] braking, holding, accelerating after the first step


def _terminal_ok(behind_end: float, ahead_end: float, v_end: float) -> np.ndarray:
    """(F,) for one action: the check on every follow-up, each ending at ``v_end``."""
    evaluator = SafetyEvaluator(ScenarioConfig(), action_grid(-6.0, 2.0, 2.0), 30, LIMIT_M)
    ego = SimpleNamespace(followups=FOLLOWUPS, speeds_mps=np.full((30, 1, 3), v_end))
    ends = (np.full((1, 3), behind_end), np.full((1, 3), ahead_end))
    return evaluator._terminal_ok(*ends, ego, S_V_LOW, S_V_HIGH, LIMIT_M)[0]


@pytest.mark.parametrize(
    "behind_end, v_end, expected",
    [
        (LIMIT_M, S_V_LOW, [False, False, False]),  # the gap exactly at the threshold
        (
            np.nextafter(LIMIT_M, np.inf),
            S_V_LOW,
            [True, True, False],
        ),  # above it, as fast as S's slowest
        (
            LIMIT_M + 5.0,
            np.nextafter(S_V_LOW, np.inf),
            [False, False, False],
        ),  # faster: S may fall back
    ],
)
def test_staying_behind_past_the_horizon(
    behind_end: float, v_end: float, expected: list[bool]
) -> None:
    assert list(_terminal_ok(behind_end, -100.0, v_end)) == expected


@pytest.mark.parametrize(
    "ahead_end, v_end, expected",
    [
        (LIMIT_M, S_V_HIGH, [False, False, False]),
        (np.nextafter(LIMIT_M, np.inf), S_V_HIGH, [False, True, True]),  # as slow as S's fastest
        (
            LIMIT_M + 5.0,
            np.nextafter(S_V_HIGH, 0.0),
            [False, False, False],
        ),  # slower: S may catch up
    ],
)
def test_staying_ahead_past_the_horizon(
    ahead_end: float, v_end: float, expected: list[bool]
) -> None:
    assert list(_terminal_ok(-100.0, ahead_end, v_end)) == expected


def test_a_window_ending_at_the_horizons_last_step_does_not_go_beyond_it() -> None:
    """[start, stop) with stop = steps ends inside the horizon; only stop = steps + 1 goes on past it."""
    inside = ConflictWindow(start=5, stop=30, steps=30)
    beyond = ConflictWindow(start=5, stop=31, steps=30)
    assert not inside.beyond_horizon and inside.horizon_steps() == (5, 29)
    assert beyond.beyond_horizon and beyond.horizon_steps() == (5, 30)
    assert ConflictWindow(start=31, stop=31, steps=30).beyond_horizon  # starts past it, never empty
    assert ConflictWindow.none(30).empty


@pytest.mark.parametrize("s_v0_mps", [18.0, 30.0])
def test_s_speeds_past_the_horizon_run_from_its_speed_at_the_end_to_v_d(s_v0_mps: float) -> None:
    """S's speed moves monotonically to v_d, so after the horizon it stays between its speed at the horizon's
    end and v_d: below v_d that end is its slowest, above v_d its fastest."""
    scenario = ScenarioConfig()
    evaluator = SafetyEvaluator(scenario, action_grid(-6.0, 2.0, 2.0), 30, LIMIT_M)
    prediction = Prediction(
        np.array([0.5, 0.3, 0.2]),
        GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0),
        150.0,
        350.0,
    )
    state = State(
        step=0,
        ego_d=100.0,
        ego_v=25.0,
        ego_lane=2,
        s_d=150.0,
        s_v=s_v0_mps,
        s_lane=0,
        s_indicating_right=True,
    )
    conflict = evaluator.conflict(state, PredictionTracker(prediction).update(state), 350.0)
    speeds = conflict.envelope.v_high_mps  # S's law known: one trajectory, both sides
    v_d, end = scenario.desired_speed, float(speeds[-1])
    assert min(s_v0_mps, v_d) < end < max(s_v0_mps, v_d)  # not there yet after 30 steps
    expected = (end, v_d) if s_v0_mps < v_d else (v_d, end)
    assert (conflict.s_v_low_mps, conflict.s_v_high_mps) == expected


@pytest.mark.parametrize(
    "s_v_mps", [12.0, 31.0]
)  # S below v_d (speeding up) and above it (slowing)
def test_an_envelopes_speeds_after_the_horizon_are_its_ends_toward_v_d(s_v_mps: float) -> None:
    """With S's parameters in a box, S's slowest and fastest speeds after the horizon are its envelope's
    end speeds, each met by v_d (every trajectory moves monotonically to v_d), not any earlier step's."""
    scenario = ScenarioConfig()
    evaluator = SafetyEvaluator(scenario, action_grid(-6.0, 2.0, 2.0), 30, LIMIT_M)
    state = State(5, 100.0, 20.0, 2, 130.0, s_v_mps, 0, True)
    adapted = AdaptedPrediction(
        probs=np.array([0.0, 1.0, 0.0]),
        feasible=np.array([False, True, False]),
        in_ego_lane=False,
        entry_low_m=150.0,
        entry_high_m=160.0,
        consistent=True,
        first_change_m=None,
        previous_s_d_m=127.5,
        s_box=SpeedBox(0.2, 0.8, 1.0, 3.0),
    )
    conflict = evaluator.conflict(state, adapted, 350.0)
    envelope, v_d = conflict.envelope, scenario.desired_speed
    assert not envelope.is_path
    assert conflict.s_v_low_mps == min(float(envelope.v_low_mps[-1]), v_d)
    assert conflict.s_v_high_mps == max(float(envelope.v_high_mps[-1]), v_d)
    assert envelope.v_low_mps[1] != envelope.v_low_mps[-1]  # the ends are not the first step's
    assert envelope.v_high_mps[1] != envelope.v_high_mps[-1]
