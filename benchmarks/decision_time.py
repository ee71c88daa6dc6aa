"""Per-decision wall time of planners on realistic states (whole episodes, kinematic simulator).

    .venv/bin/python benchmarks/decision_time.py [--planners spap mpc ...] [--episodes 40] [--n-samples 50]

Prints the median and 95th percentile over every decision; a benchmark, never a test.
"""

from __future__ import annotations

import argparse

import numpy as np

from spap.cli import CONF_DIR
from spap.config.store import register_configs
from spap.episode import make_context, run_episode
from spap.planners.base import build_planner
from spap.scenario.spec import sample_episode
from spap.sim.kinematic import KinematicSimulator


def decision_times(planner: str, episodes: int, overrides: list[str]) -> np.ndarray:
    """[s] every decision time of ``planner`` over episodes 0..episodes-1 of seed 0."""
    from hydra import compose, initialize_config_dir

    from spap.cli import to_schema

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = to_schema(compose("sweep", overrides=[f"planner={planner}", *overrides]))
    sim, plan = KinematicSimulator(cfg.scenario), build_planner(cfg.planner, cfg.scenario)
    times = []
    for episode in range(episodes):
        spec = sample_episode(0, episode, cfg.scenario, cfg.aggressiveness)
        run_episode(spec, plan, sim, cfg.scenario, make_context(spec, plan, cfg.scenario, cfg.prediction,
                                                                   cfg.aggressiveness))
        times.append(plan.decision_times_s)
    return np.concatenate(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--planners", nargs="+", default=["idm1", "mpc", "mpc_agg", "spap", "spap_agg"])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--n-samples", type=int, default=50)
    args = parser.parse_args()
    register_configs()
    print(f"{'planner':<10} {'decisions':>9} {'median ms':>10} {'p95 ms':>8}")
    for name in args.planners:
        extra = [f"planner.n_samples={args.n_samples}"] if name.startswith("spap") else []
        t = decision_times(name, args.episodes, extra) * 1e3
        print(f"{name:<10} {t.size:>9} {np.median(t):>10.3f} {np.percentile(t, 95):>8.3f}")


if __name__ == "__main__":
    main()
