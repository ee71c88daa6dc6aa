"""Real SUMO through libsumo: the same physics as the kinematic model, collisions reported."""

from __future__ import annotations

import numpy as np
import pytest

from spap.episode.simulate import make_context, run_episode
from spap.episode.worker import worker_simulator
from spap.network import diverge_position_m
from spap.planners.base import Planner, build_planner
from spap.scenario.spec import sample_episode
from spap.sim.kinematic import KinematicSimulator
from spap.sim.sumo import SumoSimulator
from tests.conftest import typed

pytestmark = pytest.mark.sumo


@pytest.mark.parametrize("planner", ["idm1", "idm3", "spap"])
def test_sumo_trajectories_equal_the_kinematic_model(planner: str) -> None:
    cfg = typed(overrides=[f"planner={planner}"])
    sumo = worker_simulator("sumo", cfg.scenario, 0)
    kin = KinematicSimulator(cfg.scenario)
    plan = build_planner(cfg.planner, cfg.scenario)
    for episode in range(12):
        spec = sample_episode(0, episode, cfg.scenario, cfg.aggressiveness)
        ctx = make_context(spec, plan, cfg.scenario, cfg.prediction)
        a = run_episode(spec, plan, sumo, cfg.scenario, ctx, keep_trace=True).trace
        b = run_episode(spec, plan, kin, cfg.scenario, ctx, keep_trace=True).trace
        for key in ("ego_d", "ego_v", "ego_accel", "s_d", "s_v", "s_lane", "unsafe"):
            np.testing.assert_allclose(
                a[key], b[key], atol=1e-9, err_msg=f"episode {episode} {key}"
            )


def test_a_bare_sumo_episode_runs_every_step_and_leaves_the_next_episode_unchanged() -> None:
    """The bench's yardstick: SUMO's own work of an episode, on the simulator the episodes use."""
    cfg = typed(overrides=["planner=idm1"])
    sumo = worker_simulator("sumo", cfg.scenario, 0)
    assert isinstance(sumo, SumoSimulator)
    plan = build_planner(cfg.planner, cfg.scenario)
    spec = sample_episode(0, 3, cfg.scenario, cfg.aggressiveness)

    def episode():  # type: ignore[no-untyped-def]
        ctx = make_context(spec, plan, cfg.scenario, cfg.prediction)
        return run_episode(spec, plan, sumo, cfg.scenario, ctx, keep_trace=True).trace

    before = episode()
    start_s = sumo._sumo.simulation.getTime()
    assert sumo.bare_episode(spec) == cfg.scenario.n_steps == 120
    # one insertion step and every control step, both vehicles removed
    elapsed_s = sumo._sumo.simulation.getTime() - start_s
    assert elapsed_s == pytest.approx((cfg.scenario.n_steps + 1) * cfg.scenario.step_s)
    assert sumo._sumo.vehicle.getIDList() == ()
    after = episode()
    for key in ("ego_d", "ego_v", "s_d", "s_v", "s_lane", "unsafe"):
        np.testing.assert_array_equal(before[key], after[key], err_msg=key)


def test_route_3_leaves_by_the_ramp_edge_in_sumo() -> None:
    cfg = typed(overrides=["planner=idm3", "scenario.route_probs=[0,0,1]", "scenario.episode_s=20"])
    sumo = worker_simulator("sumo", cfg.scenario, 0)
    plan = build_planner(cfg.planner, cfg.scenario)
    spec = sample_episode(0, 0, cfg.scenario, cfg.aggressiveness)
    trace = run_episode(
        spec,
        plan,
        sumo,
        cfg.scenario,
        make_context(spec, plan, cfg.scenario, cfg.prediction),
        keep_trace=True,
    ).trace
    lanes = trace["s_lane"]
    assert lanes[-1] == 3
    assert trace["s_d"][int(np.argmax(lanes == 3))] >= diverge_position_m()


class _Blind(Planner):
    """Holds its speed whatever S does."""

    def _plan(self, state):  # type: ignore[no-untyped-def]
        return 0.0


def test_sumo_collision_is_reported_and_counted_unsafe() -> None:
    """A speed-holding ego runs into a merging S: SUMO reports the collision on steps Eq. 6 calls unsafe."""
    cfg = typed(overrides=["scenario.route_probs=[0,1,0]"])
    kin, sumo = KinematicSimulator(cfg.scenario), worker_simulator("sumo", cfg.scenario, 0)
    plan = _Blind(cfg.planner, cfg.scenario)
    for episode in range(500):  # the first episode whose kinematic run overlaps the two cars
        spec = sample_episode(0, episode, cfg.scenario, cfg.aggressiveness)
        ctx = make_context(spec, plan, cfg.scenario, cfg.prediction)
        if run_episode(spec, plan, kin, cfg.scenario, ctx).metrics["collision_steps"]:
            break
    else:
        pytest.fail("no colliding episode in 500")
    result = run_episode(spec, plan, sumo, cfg.scenario, ctx, keep_trace=True)
    assert result.metrics["collision_steps"] > 0
    assert not result.metrics["safe"]
    collided = result.trace["collision"].astype(bool)
    assert np.all(result.trace["unsafe"][collided] == 1)


def test_a_collision_sumo_lists_again_on_later_steps_counts_once() -> None:
    """Found at full scale (IDM2, episode 2014 of seed 0): SUMO kept listing a side collision from step 70 on
    later steps, by then 10.04 m apart; only its first report is a collision. (The run had S start 15-70 m ahead.)"""
    cfg = typed(overrides=["planner=idm2", "scenario.s_gap0_m=[15,70]"])
    plan = build_planner(cfg.planner, cfg.scenario)
    spec = sample_episode(0, 2014, cfg.scenario, cfg.aggressiveness)
    ctx = make_context(spec, plan, cfg.scenario, cfg.prediction)
    result = run_episode(
        spec, plan, worker_simulator("sumo", cfg.scenario, 0), cfg.scenario, ctx, keep_trace=True
    )
    collided = result.trace["collision"].astype(bool)
    assert result.metrics["collision_steps"] == 1 and not result.metrics["safe"]
    assert np.all(result.trace["unsafe"][collided] == 1)
