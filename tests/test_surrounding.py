"""S's model: routes and lane-change points follow their configured distributions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from spap.config.schema import AggressivenessConfig
from spap.scenario.spec import sample_episode
from spap.scenario.surrounding import SurroundingDriver, s_accel_mps2
from spap.sim.dynamics import bounded_accel
from spap.sim.kinematic import KinematicSimulator
from tests.conftest import typed

N = 3000


def test_route_frequencies_follow_fixed_probabilities() -> None:
    scenario = typed(overrides=["scenario.route_probs=[0.2,0.5,0.3]"]).scenario
    agg = AggressivenessConfig()
    routes = [sample_episode(0, k, scenario, agg).route for k in range(N)]
    counts = np.bincount(routes, minlength=4)[1:]
    assert stats.chisquare(counts, f_exp=np.array([0.2, 0.5, 0.3]) * N).pvalue > 1e-3


def test_zero_probability_route_never_drawn() -> None:
    scenario = typed(overrides=["scenario.route_probs=[0,0,1]"]).scenario
    assert {sample_episode(1, k, scenario, AggressivenessConfig()).route for k in range(500)} == {3}


class _FixedDraws:
    """Stands in for an episode's generator: the Dirichlet shares and the route's uniform draw given."""

    def __init__(self, shares: list[float], route_u: float) -> None:
        self.shares, self.route_u = shares, route_u

    def dirichlet(self, alpha: list[float]) -> np.ndarray:
        return np.array(self.shares)

    def random(self) -> float:
        return self.route_u

    def uniform(self, low: float, high: float, size: int | None = None) -> np.ndarray | float:
        return np.zeros(size) if size is not None else 0.5 * (low + high)


@pytest.mark.parametrize(
    "shares, route_u, route",
    [
        ([0.25, 0.25, 0.5], 0.25 - 2**-50, 1),
        ([0.25, 0.25, 0.5], 0.25, 2),  # a draw exactly on a cumulative share goes to the next route
        ([0.25, 0.25, 0.5], 0.5, 3),
        ([0.25, 0.25, 0.5], 1.0 - 2**-53, 3),
        ([0.0, 0.5, 0.5], 0.0, 2),  # a route without share is never drawn, not even on its edge
        ([0.5, 0.0, 0.5], 0.5, 3),
    ],
)
def test_the_route_is_numpys_searchsorted_of_the_draw_in_the_cumulative_shares(
    scenario, aggressiveness, shares: list[float], route_u: float, route: int
) -> None:  # type: ignore[no-untyped-def]
    from spap.config.schema import StressConfig
    from spap.scenario.spec import _draw_behaviour

    probs, got, _, _ = _draw_behaviour(
        _FixedDraws(shares, route_u), scenario, aggressiveness, StressConfig()
    )
    numpy_route = min(1 + int(np.searchsorted(np.cumsum(shares), route_u, side="right")), 3)
    assert got == numpy_route == route and probs == tuple(shares)


def test_sampled_probabilities_are_uniform_on_the_simplex(scenario, aggressiveness) -> None:  # type: ignore[no-untyped-def]
    p = np.array([sample_episode(0, k, scenario, aggressiveness).route_probs for k in range(N)])
    assert np.allclose(p.sum(axis=1), 1.0)
    # Dirichlet(1,1,1): each marginal is Beta(1, 2).
    assert stats.kstest(p[:, 0], stats.beta(1, 2).cdf).pvalue > 1e-3


def test_lane_change_gaps_follow_eq8(scenario, aggressiveness) -> None:  # type: ignore[no-untyped-def]
    specs = [sample_episode(0, k, scenario, aggressiveness) for k in range(N)]
    q = np.array([s.q_a for s in specs])
    gaps = np.array([s.lc_gaps_m for s in specs])
    noise = gaps - (scenario.lc_aggr_coeff_m * q + scenario.lc_const_m)[:, None]
    w = scenario.lc_noise_halfwidth_m
    assert np.all(np.abs(noise) <= w + 1e-9)  # bounded support
    for column in noise.T:  # d_n ~ U[-w, w], independent of q_a
        assert stats.kstest(column, stats.uniform(-w, 2 * w).cdf).pvalue > 1e-3
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.06  # the two gaps differ
    assert stats.kstest(q, stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_aggressive_drivers_change_sooner(scenario) -> None:  # type: ignore[no-untyped-def]
    aggressive = [
        sample_episode(0, k, scenario, AggressivenessConfig("aggressive", 1.0, 1.0))
        for k in range(300)
    ]
    timid = [
        sample_episode(0, k, scenario, AggressivenessConfig("timid", -1.0, -1.0))
        for k in range(300)
    ]
    assert np.mean([s.lc_gaps_m for s in aggressive]) < np.mean([s.lc_gaps_m for s in timid]) - 20


def test_episode_draws_depend_only_on_seed_and_episode(scenario, aggressiveness) -> None:  # type: ignore[no-untyped-def]
    assert sample_episode(3, 17, scenario, aggressiveness) == sample_episode(
        3, 17, scenario, aggressiveness
    )
    assert sample_episode(3, 17, scenario, aggressiveness) != sample_episode(
        3, 18, scenario, aggressiveness
    )
    assert sample_episode(3, 17, scenario, aggressiveness) != sample_episode(
        4, 17, scenario, aggressiveness
    )


def test_fixing_route_probs_keeps_the_rest_of_the_episode(scenario, aggressiveness) -> None:  # type: ignore[no-untyped-def]
    fixed = typed(overrides=["scenario.route_probs=[0.4,0.4,0.2]"]).scenario
    a, b = (
        sample_episode(0, 5, scenario, aggressiveness),
        sample_episode(0, 5, fixed, aggressiveness),
    )
    assert (a.q_a, a.lc_gaps_m, a.lc0_m, a.ego_v0_mps, a.s_d0_m, a.s_v0_mps) == (
        b.q_a,
        b.lc_gaps_m,
        b.lc0_m,
        b.ego_v0_mps,
        b.s_d0_m,
        b.s_v0_mps,
    )
    assert a.route_probs != b.route_probs
    assert b.route_probs == pytest.approx((0.4, 0.4, 0.2))


@pytest.mark.parametrize("route, final_lane", [(1, 1), (2, 2), (3, 3)])
def test_lane_changes_happen_at_their_points_and_route_3_exits(route: int, final_lane: int) -> None:
    scenario = typed(
        overrides=[f"scenario.route_probs=[{int(route == 1)},{int(route == 2)},{int(route == 3)}]"]
    ).scenario
    spec = sample_episode(0, 7, scenario, AggressivenessConfig())
    driver, sim = SurroundingDriver(spec, scenario), KinematicSimulator(scenario)
    state = sim.reset(spec)
    lanes, positions = [state.s_lane], [state.s_d]
    for _ in range(400):  # 40 s: long enough to reach the ramp
        accel, lane = driver.act(state)
        state = sim.step(0.0, bounded_accel(state.s_v, accel, scenario.step_s), lane)
        lanes.append(state.s_lane)
        positions.append(state.s_d)
    lanes_arr, pos = np.array(lanes), np.array(positions)
    assert lanes_arr[-1] == final_lane
    assert np.all(np.diff(lanes_arr) >= 0)  # S never moves back left
    lc1, lc2 = spec.lane_change_points_m
    first = int(np.argmax(lanes_arr >= 1))
    # commanded once d_S reached d_lc^1, seen the next step
    assert pos[first - 1] >= lc1 > pos[first - 2]
    if route > 1:
        second = int(np.argmax(lanes_arr >= 2))
        assert pos[second - 1] >= lc2 > pos[second - 2]


def test_s_speed_keeping_converges_to_v_d(scenario) -> None:  # type: ignore[no-untyped-def]
    v = 15.0
    for _ in range(200):
        accel = s_accel_mps2(v, scenario, scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2)
        v += bounded_accel(v, float(accel), scenario.step_s) * scenario.step_s
    assert v == pytest.approx(scenario.desired_speed, abs=0.01)
