"""MPC's compiled QP rows (``spap.planners.qp_rows``) at the edges of their contracts: the extreme plans the
viability check compares with, a speed bound pinned to one value, and a plan outside its own block bounds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.planners.kernels import ego_rollouts
from spap.planners.qp_rows import AHEAD, BEHIND, _extreme_position, branch_bounds, verified_plan

STEP_S, V_MAX_MPS, STEPS = 0.1, 30.0, 30  # [s], [m/s], horizon steps
A_MIN, A_MAX = -6.0, 2.0  # [m/s^2]


@settings(max_examples=200)
@given(
    tau=st.integers(1, STEPS),
    v0_mps=st.floats(0.0, V_MAX_MPS),
    accel_mps2=st.sampled_from([A_MIN, -2.0, 0.0, 1.0, A_MAX]),
)
def test_an_extreme_position_is_the_plan_holding_that_acceleration(
    tau: int, v0_mps: float, accel_mps2: float
) -> None:
    """Full acceleration or full braking from the first step on: the ego rollout whose action and
    follow-up are both that acceleration (speeds clipped to [0, v_max])."""
    accel = np.array([accel_mps2])
    positions, _, _ = ego_rollouts(v0_mps, accel, accel, STEP_S, V_MAX_MPS, STEPS)
    got = _extreme_position(float(tau), float(STEPS), v0_mps, accel_mps2, STEP_S, V_MAX_MPS)
    assert abs(got - positions[tau - 1, 0, 0]) <= 1e-9


def _bounds(s_v_low_mps: float, s_v_high_mps: float, v0_mps: float = 25.0):  # type: ignore[no-untyped-def]
    """No window (first..last = 1..0), a conflict lasting past the horizon (the terminal speed rows)."""
    far = np.full(STEPS + 1, 1e4)  # S far ahead: no position row
    return branch_bounds(
        v0_mps, 0.0, far, far, STEP_S * np.arange(1, STEPS + 1), 1, 0, True,
        s_v_low_mps, s_v_high_mps, 10.0, 3, A_MIN, A_MAX, V_MAX_MPS, STEP_S, 0.025,
    )  # fmt: skip


def test_a_terminal_speed_bound_equal_to_the_speed_limit_leaves_the_branch_viable() -> None:
    """Ahead of S with S's fastest speed exactly v_max: the last speed row is pinned to v_max - v0, which
    a plan can meet, so the ahead branch stays viable; above v_max it cannot."""
    lower, upper, viable = _bounds(20.0, V_MAX_MPS)
    speed_last = 3 + STEPS - 1
    assert lower[AHEAD, speed_last] == upper[AHEAD, speed_last] == V_MAX_MPS - 25.0
    assert viable[AHEAD] and viable[BEHIND]
    _, _, beyond = _bounds(20.0, np.nextafter(V_MAX_MPS, np.inf))
    assert not beyond[AHEAD] and beyond[BEHIND]


def test_a_plan_outside_its_own_block_bounds_is_not_verified() -> None:
    """Blocks are clipped to [a_min, a_max] and then checked against their rows' bounds (within the slack):
    a block bound tighter than the clip rejects the plan, whatever the other rows say."""
    z = np.array([1.0, 0.0])
    no_rows = np.zeros((0, 2))
    lower, upper = np.array([-1.0, -1.0]), np.array([0.5, 1.0])  # block 0 at most 0.5 m/s^2
    blocks, ok, clearance = verified_plan(z, no_rows, lower, upper, A_MIN, A_MAX, 0.025, 0)
    assert list(blocks) == [1.0, 0.0] and not ok and clearance == np.inf
    _, ok_inside, _ = verified_plan(z, no_rows, lower, np.array([1.0, 1.0]), A_MIN, A_MAX, 0.025, 0)
    assert ok_inside


def _window_bounds(s_d_m: float):  # type: ignore[no-untyped-def]
    """S ``s_d_m`` ahead at every step, a window of steps 5..10, no terminal rows, v0 = 25 m/s."""
    s_path = np.full(STEPS + 1, s_d_m)
    return branch_bounds(
        25.0, 0.0, s_path, s_path, STEP_S * np.arange(1, STEPS + 1), 5, 10, False,
        0.0, 0.0, 10.0, 3, A_MIN, A_MAX, V_MAX_MPS, STEP_S, 0.025,
    )  # fmt: skip


def test_a_branch_whose_position_bound_no_plan_reaches_is_not_viable() -> None:
    """Behind S needs d_E(tau) <= S - gap on the window, ahead d_E(tau) >= S + gap. S 40 m ahead: braking
    keeps the ego behind, no acceleration gets it ahead; S 100 m behind: the other way round; S exactly
    where full acceleration reaches S + gap at the window's first step: ahead is (just) viable."""
    _, _, viable = _window_bounds(40.0)
    assert viable[BEHIND] and not viable[AHEAD]
    _, _, far_behind = _window_bounds(-100.0)
    assert far_behind[AHEAD] and not far_behind[BEHIND]
    farthest = _extreme_position(5.0, float(STEPS), 25.0, A_MAX, STEP_S, V_MAX_MPS)
    _, _, exact = _window_bounds(farthest - 10.0)
    assert exact[AHEAD]
    _, _, beyond = _window_bounds(
        farthest - 10.0 + 0.1
    )  # 0.1 m more than it reaches, past the slack
    assert not beyond[AHEAD]


def test_a_plan_exactly_at_a_rows_bound_plus_the_slack_is_verified() -> None:
    """|row - bound| up to the slack is within tolerance, on both sides; a hair beyond is not."""
    z, rows = np.array([1.0, 0.0]), np.array([[1.0, 0.0]])  # the row's value: 1.0
    slack = 0.5  # (0.5 + 0.5 and 1.5 - 0.5 are exact)
    blocks_lo, blocks_hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])

    def verified(low: float, high: float) -> bool:
        lower, upper = np.append(blocks_lo, low), np.append(blocks_hi, high)
        return bool(verified_plan(z, rows, lower, upper, A_MIN, A_MAX, slack, 0)[1])

    assert verified(-1.0, 0.5) and verified(1.5, 3.0)
    assert not verified(-1.0, 0.5 - 1e-12) and not verified(1.5 + 1e-12, 3.0)


def _bounds_with_slack(s_d_m: float, slack_m: float):  # type: ignore[no-untyped-def]
    s_path = np.full(STEPS + 1, s_d_m)
    return branch_bounds(
        25.0, 0.0, s_path, s_path, STEP_S * np.arange(1, STEPS + 1), 5, 10, False,
        0.0, 0.0, 10.0, 3, A_MIN, A_MAX, V_MAX_MPS, STEP_S, slack_m,
    )  # fmt: skip


def _reach(tau: int, accel_mps2: float) -> float:
    """d_E(tau) - d_E(0) - tau dt v0 [m] of holding ``accel_mps2``, as the viability check computes it."""
    free_run = (STEP_S * np.arange(1, STEPS + 1))[tau - 1] * 25.0
    return (
        _extreme_position(float(tau), float(STEPS), 25.0, accel_mps2, STEP_S, V_MAX_MPS) - free_run
    )


def test_a_plan_reaching_a_position_bound_exactly_at_the_slack_keeps_its_branch_viable() -> None:
    """The check is `>=` / `<=` within the slack. Ahead binds at the window's first step (5): with the
    slack exactly the distance full acceleration falls short of S + gap, the branch is viable; 1e-12 m
    less, not. Behind binds at its last step (10), against full braking, alike. (The slack is the
    difference of two close floats, so bound - slack and bound + slack land exactly on the plan.)"""
    ahead_row, behind_row = 3 + STEPS + 0, 3 + STEPS + 5
    reach_ahead = _reach(5, A_MAX)
    # lower = S - free run + gap (free run 12.5 m at step 5): S puts it 0.02 m above the reach
    s_ahead = reach_ahead + 12.5 - 10.0 + 0.02
    lower = _bounds_with_slack(s_ahead, 0.025)[0]
    slack = lower[AHEAD, ahead_row] - reach_ahead
    assert lower[AHEAD, ahead_row] - slack == reach_ahead and 0 < slack < 0.05
    assert _bounds_with_slack(s_ahead, slack)[2][AHEAD]
    assert not _bounds_with_slack(s_ahead, slack - 1e-12)[2][AHEAD]
    reach_behind = _reach(10, A_MIN)
    s_behind = (
        reach_behind + 25.0 + 10.0 - 0.02
    )  # upper = S - 25 m - gap: 0.02 m short of the reach
    upper = _bounds_with_slack(s_behind, 0.025)[1]
    slack = reach_behind - upper[BEHIND, behind_row]
    assert upper[BEHIND, behind_row] + slack == reach_behind and 0 < slack < 0.05
    assert _bounds_with_slack(s_behind, slack)[2][BEHIND]
    assert not _bounds_with_slack(s_behind, slack - 1e-12)[2][BEHIND]


def test_one_block_still_bounds_every_speed_row() -> None:
    """Rows nb .. nb + H - 1 are the speeds' [-v0, v_max - v0], whatever the number of blocks."""
    s_path = np.full(STEPS + 1, 1e4)
    for n_blocks in (1, 2, 3):
        lower, upper, _ = branch_bounds(
            25.0, 0.0, s_path, s_path, STEP_S * np.arange(1, STEPS + 1), 1, 0, False,
            0.0, 0.0, 10.0, n_blocks, A_MIN, A_MAX, V_MAX_MPS, STEP_S, 0.025,
        )  # fmt: skip
        speeds = slice(n_blocks, n_blocks + STEPS)
        assert (lower[:, speeds] == -25.0).all() and (upper[:, speeds] == V_MAX_MPS - 25.0).all()
        assert lower.shape == (2, n_blocks + STEPS)


def test_a_block_exactly_at_its_bound_plus_the_slack_is_verified() -> None:
    """The blocks' own rows have the same tolerance as the others, on both sides."""
    no_rows, slack = np.zeros((0, 1)), 0.5

    def verified(block: float, low: float, high: float) -> bool:
        z, lower, upper = np.array([block]), np.array([low]), np.array([high])
        return bool(verified_plan(z, no_rows, lower, upper, A_MIN, A_MAX, slack, 0)[1])

    assert verified(1.0, -2.0, 0.5) and verified(-1.0, -0.5, 2.0)
    assert not verified(1.0, -2.0, 0.5 - 1e-12) and not verified(-1.0, -0.5 + 1e-12, 2.0)
