"""The compiled kernels (``spap.planners.kernels``) at the edges of their contracts: a clearance exactly
at the threshold counts as a conflict, a revealed plan clear of S keeps its reward, and a union window's
steps are cut at the horizon."""

from __future__ import annotations

import numpy as np
import pytest

from spap.planners.kernels import conflict_steps, gap_profile, reward_after_reveal, s_path
from spap.sim.dynamics import ballistic_step, bounded_accel

STEP_S, V_MAX_MPS = 0.1, 30.0  # [s], [m/s]


def test_a_clearance_exactly_at_the_threshold_is_a_conflict_step() -> None:
    """S 5, 10 and 20 m ahead of an ego standing still, threshold 10 m: step 2's clearance is exactly the
    threshold, so it is the last conflicting step (step 3's is clear)."""
    positions = np.zeros((3, 1, 1))
    s_ahead = np.array([5.0, 10.0, 20.0])
    window_min, _, _, last_bad_a, last_bad_b = gap_profile(
        positions, s_ahead, s_ahead, 10.0, 1, 3, 3, 1
    )
    assert last_bad_a[0, 0] == 2 and last_bad_b[0, 0] == 1  # rows_b = 1: only step 1 is looked at
    assert window_min[0, 0] == 5.0


def test_the_clearances_at_the_horizons_end_are_the_last_steps() -> None:
    """S 5, 10 and 20 m ahead (its envelope 4 m wide at the end) of an ego standing still: at step 3 the ego
    is 20 m behind S's low side and 24 m below its high side."""
    positions = np.zeros((3, 1, 1))
    _, behind_end, ahead_end, _, _ = gap_profile(
        positions, np.array([5.0, 10.0, 20.0]), np.array([5.0, 12.0, 24.0]), 10.0, 1, 3, 3, 3
    )
    assert behind_end[0, 0] == 20.0 and ahead_end[0, 0] == -24.0


def _s_path_loop(v0_mps: float, gain: float, desired: float, steps: int) -> tuple[list, list]:
    """S's speed keeping step by step as the simulator runs it (the law, its bounds, bounded_accel, the
    ballistic update)."""
    d, v = [0.0], [v0_mps]
    for _ in range(steps):
        accel = min(max(gain * (desired - v[-1]), -3.0), 2.0)
        accel = bounded_accel(v[-1], accel, STEP_S)
        position, speed = ballistic_step(d[-1], v[-1], accel, STEP_S)
        d.append(position)
        v.append(speed)
    return d, v


def test_s_modelled_path_is_the_simulators_and_stops_without_reversing() -> None:
    """S above its desired speed brakes at its a_min (-3 m/s^2) and, with a gain that would overshoot, stops at
    exactly 0 m/s (the speed floor), as the simulator's own step does; below it, it speeds up."""
    for v0, gain, desired in ((1.0, 20.0, 0.0), (30.0, 0.5, 25.0), (15.0, 0.5, 25.0)):
        d, v = s_path(0.0, v0, gain, desired, -3.0, 2.0, STEP_S, 8)
        expected_d, expected_v = _s_path_loop(v0, gain, desired, 8)
        assert list(v) == expected_v and list(d) == expected_d
    _, v = s_path(0.0, 1.0, 20.0, 0.0, -3.0, 2.0, STEP_S, 8)
    assert min(v) == 0.0 and v[-1] == 0.0 and np.all(np.diff(v) <= 0)


def _reveal(s_ahead_m: np.ndarray | float, reveal_step: int = 2, conflict_stop: int = 6) -> float:
    """Q [m/s summed] of holding 25 m/s until S is revealed at ``reveal_step``, then the best follow-up, with S
    ``s_ahead_m`` ahead (one value, or one per step) and in the ego's lane throughout (conflict_stop past
    the horizon, unless ``conflict_stop`` says S leaves it earlier)."""
    return float(_reveal_table(s_ahead_m, [reveal_step], conflict_stop)[0])


def _reveal_table(
    s_ahead_m: np.ndarray | float, reveal_steps: list[int], conflict_stop: int = 6
) -> np.ndarray:
    """``_reveal``'s Q for each of ``reveal_steps``, in their order."""
    steps = 5
    followups = np.array([0.0, 1.0])  # [m/s^2] the grid's follow-ups, one plan each (F = 2)
    speeds = np.full((steps, 1, 2), 25.0)  # entry [0, 0]: the plan that holds 25 m/s (f = 0)
    positions = np.repeat((STEP_S * 25.0 * np.arange(1, steps + 1)).reshape(steps, 1, 1), 2, axis=2)
    table = reward_after_reveal(
        speeds, positions, followups, np.broadcast_to(s_ahead_m, steps).astype(float), STEP_S,
        V_MAX_MPS, 10.0, steps, np.array(reveal_steps), conflict_stop,
    )  # fmt: skip
    return np.asarray(table[0, 0, :])


def test_a_plan_clear_of_s_after_the_reveal_takes_the_best_follow_up() -> None:
    """S far ahead: from step 2 on the ego accelerates (the largest follow-up, 1 m/s^2): 2 x 25 m/s, then
    25.1, 25.2, 25.3. S within the threshold at the reveal: no follow-up is clear."""
    assert abs(_reveal(1e3) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9
    assert _reveal(5.0) == -np.inf


def test_a_follow_up_that_would_close_in_on_s_is_passed_over_for_one_that_stays_clear() -> None:
    """S 22.52 m ahead of the start at the last step only: holding 25 m/s the ego is at 12.5 m there (gap
    10.02 m, clear), accelerating at 1 m/s^2 from the reveal at step 2 it is at 12.545 m (the trapezoid of
    its speeds; gap 9.975 m, a conflict), so the hold is the best follow-up: 5 x 25 m/s."""
    s_ahead = np.array([1e3, 1e3, 1e3, 1e3, 22.52])
    assert abs(_reveal(s_ahead) - 125.0) <= 1e-9


def test_a_reveal_at_the_horizons_last_step_still_needs_that_step_clear() -> None:
    """Revealed at step R = 5 itself: no follow-up is left to choose, but the plan must be clear at step 5
    (Q of the 5 steps at 25 m/s), and with S within the threshold there it has none."""
    assert _reveal(1e3, reveal_step=5) == 125.0
    assert _reveal(5.0, reveal_step=5) == -np.inf
    assert _reveal(1e3, reveal_step=6) == 125.0  # past the horizon: no constraint within it


def test_a_conflict_that_ends_at_the_reveal_constrains_nothing() -> None:
    """S within the threshold throughout but out of the ego's lane from the reveal step on (conflict_stop =
    rho = 2): the plan is clear and takes the largest follow-up; one step later (conflict_stop = 3) the
    reveal step itself conflicts."""
    assert abs(_reveal(5.0, conflict_stop=2) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9
    assert _reveal(5.0, conflict_stop=3) == -np.inf


def test_s_exactly_at_the_threshold_at_the_reveal_is_a_conflict() -> None:
    """S exactly 10 m (the threshold) ahead of the ego at the reveal step and far at every other: no follow-up
    can undo the conflict at the reveal; 1 cm farther, the best follow-up is free."""
    at = np.array([1e3, 15.0, 1e3, 1e3, 1e3])  # the ego is at 5 m at step 2
    assert _reveal(at) == -np.inf
    assert abs(_reveal(at + np.array([0, 0.01, 0, 0, 0])) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9


def test_reveal_steps_in_any_order_each_get_their_reward() -> None:
    """The table's columns follow the reveal steps given, one past the horizon among them."""
    table = _reveal_table(1e3, [6, 2, 5])
    assert table[0] == 125.0 and table[2] == 125.0
    assert abs(table[1] - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9


def test_after_the_reveal_a_step_at_exactly_the_threshold_is_a_conflict_and_the_windows_end_is_free() -> (
    None
):
    """S exactly 10 m ahead of the holding ego at step 3 (at 17.5 m; accelerating, the ego is 7.505 m along):
    no follow-up stays clear. With S leaving the ego's lane at step 3 (conflict_stop = 3), step 3 constrains
    nothing and the largest follow-up is free."""
    at = np.array([1e3, 1e3, 17.5, 1e3, 1e3])
    assert _reveal(at) == -np.inf
    close = np.array([1e3, 1e3, 10.0, 1e3, 1e3])
    assert _reveal(close) == -np.inf
    assert abs(_reveal(close, conflict_stop=3) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9


STEPS_H = 80  # a horizon of 80 steps, reward horizon 20


@pytest.mark.parametrize(
    ("start", "stop", "first_last"),
    [
        pytest.param(5, 5, (1, 0), id="empty inside the horizon"),
        pytest.param(7, 5, (1, 0), id="start past stop inside the horizon"),
        pytest.param(STEPS_H, STEPS_H, (1, 0), id="empty, ending at the horizon's last step"),
        pytest.param(3, 9, (3, 8), id="steps 3..8"),
        pytest.param(
            3, STEPS_H, (3, STEPS_H - 1), id="ending at the horizon: its last step outside"
        ),
        pytest.param(3, STEPS_H + 1, (3, STEPS_H), id="reaching the horizon's last step"),
        pytest.param(3, STEPS_H + 9, (3, STEPS_H), id="going on past the horizon: cut at it"),
        pytest.param(STEPS_H + 4, STEPS_H + 9, (STEPS_H, STEPS_H), id="starting past the horizon"),
        pytest.param(
            STEPS_H + 4, STEPS_H + 2, (STEPS_H, STEPS_H), id="past the horizon, start > stop"
        ),
    ],
)
def test_a_union_windows_steps_are_its_one_based_steps_inside_the_horizon(
    start: int, stop: int, first_last: tuple[int, int]
) -> None:
    """``conflict_steps`` on the union window [start, stop): (1, 0) when it is empty inside the horizon; its
    steps cut at the horizon otherwise, a window past the horizon judged at the horizon's last step; S's
    speeds after the horizon reach towards v_d from the envelope's ends."""
    first, last, rows_exit, v_low, v_high = conflict_steps(
        start, stop, 12, STEPS_H, 20, 18.0, 27.0, 25.0
    )
    assert (first, last) == first_last
    assert rows_exit == 11 and (v_low, v_high) == (18.0, 27.0)
