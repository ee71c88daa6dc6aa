"""What the planners see of S each step: the true state, or with noise on S's position and speed.

The noise (``stress.s_position_noise_m``, ``s_speed_noise_mps``) is drawn for the whole episode at once from the
episode's observation stream, as unit draws scaled by each key's size: an episode is the same episode with and
without it, and a larger size is the same draws scaled up. S's lane and indicator are observed exactly; an
observed speed below 0 is read as 0. The metrics always use the true state.
"""

from __future__ import annotations

import numpy as np

from spap.config.schema import NoiseLaw, StressConfig
from spap.scenario.spec import OBSERVATION_STREAM, EpisodeSpec, episode_rng
from spap.scenario.state import State


class Observer:
    """S's observed state for one episode (the truth itself when no noise is configured)."""

    def __init__(self, spec: EpisodeSpec, stress: StressConfig, n_steps: int) -> None:
        self._noise: np.ndarray | None = None  # (steps + 1, 2) [m, m/s] per step: d_S, v_S
        if not stress.observes_noise:
            return
        rng = episode_rng(spec.seed, spec.episode, OBSERVATION_STREAM)
        shape = (n_steps + 1, 2)
        unit = (
            rng.standard_normal(shape)
            if NoiseLaw(stress.observation_noise) is NoiseLaw.gaussian
            else rng.uniform(-1.0, 1.0, shape)
        )
        self._noise = unit * np.array([stress.s_position_noise_m, stress.s_speed_noise_mps])

    def observe(self, state: State) -> State:
        """``state`` as the planners see it: S's position and speed with this step's noise."""
        if self._noise is None:
            return state
        position_m, speed_mps = self._noise[state.step]
        return state._replace(
            s_d=state.s_d + float(position_m), s_v=max(state.s_v + float(speed_mps), 0.0)
        )
