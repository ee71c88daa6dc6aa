"""How much SPAP's choice depends on its draw of N_s samples: the mechanism behind Table II's speed column.

SPAP runs with a large reference draw (``reference_samples`` per action, close to the exact expectation)
and keeps each sample's reward at every decision. For each N_s, ``resamples`` subsets of N_s of those
samples (one subset per action when the planner draws per action, as Alg. 1-3 do) give the Omega a
planner with N_s samples would have computed there, and so its choice. Per N_s this yields the share of
decisions whose choice changes, the acceleration that costs, and how Omega's noise compares with the
margin between the best and second-best safe action. It is a diagnostic of ours, not in the paper.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np
import pandas as pd

from spap.config.pipelines import SweepConfig
from spap.config.planners import SpapPlannerConfig
from spap.episode.simulate import simulate_episode
from spap.episode.worker import worker_simulator
from spap.planners.base import build_planner
from spap.planners.spap import Evaluation, SpapPlanner, last_argmax, safe_phi
from spap.scenario.spec import CHECK_STREAM, episode_rng
from spap.scenario.state import State

log = logging.getLogger(__name__)

DRAW_TOLERANCE_MPS = 1e-9  # [m/s] samples whose rewards differ by less are the same reward
COLUMNS = [
    "planner",
    "n_samples",
    "decisions",
    "draw_dependent_share",
    "choice_changed_share",
    "accel_lost_mps2",
    "omega_noise_sd_mps",
    "phi_margin_mps",
    "episodes",
    "reference_samples",
    "resamples",
]


def resampled_choices(
    evaluation: Evaluation,
    config: SpapPlannerConfig,
    n_samples: int,
    resamples: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """(resamples,) the action index Alg. 1 picks from ``n_samples`` of the evaluation's kept samples."""
    # (A, M), or (A, F, M) for reward_model=recourse (max over F after the mean)
    samples = evaluation.reward_samples
    assert samples is not None, "the evaluator must keep its samples (keep_samples=True)"
    # per action: every action its own subset
    rows = samples.shape[0] if config.samples_per_action else 1
    picks = rng.integers(
        0, samples.shape[-1], size=(resamples, rows, *([1] * (samples.ndim - 2)), n_samples)
    )
    shape = (resamples, *samples.shape[:-1], n_samples)
    omega = np.take_along_axis(samples[None], np.broadcast_to(picks, shape), axis=-1).mean(axis=-1)
    if samples.ndim == 3:
        omega = omega.max(axis=2)  # (resamples, A): the best follow-up for this subset
    return last_argmax(safe_phi(omega, evaluation.min_gap_m, evaluation.safe, config))


def decision_effects(
    evaluation: Evaluation,
    reference_index: int,
    config: SpapPlannerConfig,
    n_samples_values: list[int],
    resamples: int,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """One decision: does Omega depend on the draw, Omega's noise and margin, and under each N_s as key
    (share of changed choices, mean acceleration lost)."""
    samples = evaluation.reward_samples
    assert samples is not None
    if samples.ndim == 3:  # recourse: each sample's value under the follow-up the full set chooses
        best = np.argmax(samples.mean(axis=2), axis=1)
        samples = samples[np.arange(samples.shape[0]), best]
    safe_samples = samples[evaluation.safe]  # (safe A, M)
    phi = np.sort(
        safe_phi(evaluation.expected_reward, evaluation.min_gap_m, evaluation.safe, config)[
            evaluation.safe
        ]
    )
    out: dict[Any, Any] = {
        "draw_dependent": bool(np.any(np.ptp(safe_samples, axis=1) > DRAW_TOLERANCE_MPS)),
        "sample_sd_mps": float(safe_samples.std(axis=1).mean()),
        "phi_margin_mps": float(phi[-1] - phi[-2]) if phi.size > 1 else np.nan,
    }
    for n in n_samples_values:
        chosen = resampled_choices(evaluation, config, n, resamples, rng)
        out[n] = (
            float(np.mean(chosen != reference_index)),
            float(np.mean(evaluation.actions[reference_index] - evaluation.actions[chosen])),
        )
    return out


def measure(
    config: SweepConfig,
    episodes: int,
    n_samples_values: list[int],
    reference_samples: int,
    resamples: int,
    simulator_name: str = "sumo",
) -> pd.DataFrame:
    """Run SPAP with ``reference_samples`` on episodes 0 .. episodes-1 and summarise each N_s (COLUMNS)."""
    planner_config = dataclasses.replace(config.planner, n_samples=reference_samples)
    planner = build_planner(planner_config, config.scenario)
    if not isinstance(planner, SpapPlanner):
        raise TypeError(f"the sampling check needs a SPAP planner, not {type(planner).__name__}")
    planner.evaluator.keep_samples = True
    simulator = worker_simulator(simulator_name, config.scenario, config.seed)
    records: list[dict[str, Any]] = []

    def check(state: State, ego_accel: float, _: Any) -> None:
        last = planner.diagnostics
        # after the last step, or no safe action to choose from
        if np.isnan(ego_accel) or last.fallback or last.index is None:
            return
        records.append(
            decision_effects(
                last.evaluation, last.index, planner.config, n_samples_values, resamples, rng
            )
        )

    for episode in range(episodes):
        # read by ``check`` during this episode
        rng = episode_rng(config.seed, episode, CHECK_STREAM)
        simulate_episode(config, episode, planner, simulator, on_step=check)
    log.info("sampling check: %d episodes, %d decisions", episodes, len(records))
    return summarise(records, planner_config, n_samples_values, episodes, resamples)


def summarise(
    records: list[dict[str, Any]],
    config: SpapPlannerConfig,
    n_samples_values: list[int],
    episodes: int,
    resamples: int,
) -> pd.DataFrame:
    """One row per N_s; noise and margin are medians over the decisions whose Omega depends on the draw."""
    dependent = [r for r in records if r["draw_dependent"]]
    sample_sd = np.array([r["sample_sd_mps"] for r in dependent])
    margins = np.array([r["phi_margin_mps"] for r in dependent])
    margin = float(np.nanmedian(margins)) if np.isfinite(margins).any() else np.nan
    rows = []
    for n in n_samples_values:
        changed = np.array([r[n] for r in records]).reshape(-1, 2)  # type: ignore[index]  # (decisions, 2)
        share, lost = changed.mean(axis=0) if records else (np.nan, np.nan)
        rows.append(
            {
                "planner": config.display_name,
                "n_samples": int(n),
                "decisions": len(records),
                "draw_dependent_share": len(dependent) / len(records) if records else np.nan,
                "choice_changed_share": float(share),
                "accel_lost_mps2": float(lost),
                "omega_noise_sd_mps": float(np.median(sample_sd) / np.sqrt(n))
                if dependent
                else 0.0,
                "phi_margin_mps": margin,
                "episodes": episodes,
                "reference_samples": config.n_samples,
                "resamples": resamples,
            }
        )
    return pd.DataFrame(rows, columns=COLUMNS)


def markdown(frame: pd.DataFrame) -> str:
    """The check as a table with a sentence on how it was made."""
    first = frame.iloc[0]
    lines = [
        f"How much the draw of samples matters (ours, not in the paper): SPAP with {first.reference_samples} "
        f"samples per action on episodes 0-{first.episodes - 1}, {first.decisions} decisions; at each, "
        f"{first.resamples} subsets of N_s of its samples give the choice a planner with N_s samples would make. "
        "Noise and margin: medians over the decisions whose Omega depends on the draw at all.",
        "",
        "| planner | N_s | Omega depends on the draw | choice changes | acceleration lost (m/s^2) | "
        "noise sd of Omega (m/s) | margin best - second phi (m/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in frame.itertuples():
        margin = "-" if pd.isna(r.phi_margin_mps) else f"{r.phi_margin_mps:.3f}"
        lines.append(
            f"| {r.planner} | {r.n_samples} | {100 * r.draw_dependent_share:.1f}% | "
            f"{100 * r.choice_changed_share:.2f}% | {r.accel_lost_mps2:.4f} | {r.omega_noise_sd_mps:.3f} | "
            f"{margin} |"
        )
    return "\n".join(lines) + "\n"
