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


@settings(max_examples=200, deadline=None)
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
