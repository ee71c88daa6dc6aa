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
