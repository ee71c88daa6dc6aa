"""This process's simulator: started once and reused across episodes (libsumo is one simulation per process)."""

from __future__ import annotations

import logging
from typing import Any

from spap.config.schema import ScenarioConfig
from spap.sim.base import Simulator

log = logging.getLogger(__name__)
# kinematic: the pure-Python model, for fast tests and cross-checks
SIMULATORS = ("sumo", "kinematic")

_SIMULATOR: Simulator | None = None
_SIMULATOR_KEY: tuple[Any, ...] | None = None


def make_simulator(name: str, scenario: ScenarioConfig, seed: int = 0) -> Simulator:
    """A new, unstarted simulator by name: 'sumo' (the real one) or 'kinematic'."""
    if name == "sumo":
        from spap.sim.sumo import SumoSimulator

        return SumoSimulator(scenario, seed=seed)
    if name == "kinematic":
        from spap.sim.kinematic import KinematicSimulator

        return KinematicSimulator(scenario)
    raise ValueError(f"unknown simulator {name!r}: expected one of {', '.join(SIMULATORS)}")


def worker_simulator(name: str, scenario: ScenarioConfig, seed: int) -> Simulator:
    """This process's simulator, started once; restarted only if the physics settings change."""
    global _SIMULATOR, _SIMULATOR_KEY
    key = (name, scenario.step_s, scenario.vehicle_length_m, seed)
    if _SIMULATOR is None or _SIMULATOR_KEY != key:
        if _SIMULATOR is not None:
            _SIMULATOR.close()
        _SIMULATOR = make_simulator(name, scenario, seed=seed)
        _SIMULATOR.start()
        _SIMULATOR_KEY = key
    return _SIMULATOR


def restart_simulator() -> None:
    """Drop this process's simulator; the next episode starts a fresh one."""
    global _SIMULATOR, _SIMULATOR_KEY
    if _SIMULATOR is not None:
        try:
            _SIMULATOR.close()
        except Exception as exc:  # a broken simulation may fail to close; it is replaced either way
            log.debug("closing a failed simulator raised %s", exc)
    _SIMULATOR, _SIMULATOR_KEY = None, None
