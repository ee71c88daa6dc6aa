"""Per-episode rerun recordings: the road, both vehicles, and why the planner did what it did.

An ``EpisodeRecorder`` is the ``on_step`` hook of ``run_episode``; it logs, on
the timelines ``step`` and ``sim_time``:

- ``road/...``: lane lines and the ramp (static), E and S as 2D boxes with
  their lane and indicator in the label; for SPAP/MPC the predicted occupancy
  of S in the ego's lane (the union set) and MPC's planned ego path;
- ``speed/ego``, ``speed/s``, ``accel/ego`` (commanded), ``gap/actual``
  (d_S - d_E), ``gap/worst_case`` (MinGap delta_d of the chosen action);
- ``prediction/p1..p3``: route probabilities after Adapt (the paper's Fig. 3);
- ``planner/candidates``: SPAP's actions (x: acceleration, y: expected mean
  speed; green safe, red unsafe, large the chosen one); for MPC its feasible
  branches (behind / ahead; x: first acceleration, y: minus the QP cost);
- ``events``: lane changes, route decided, S leaving by the ramp, unsafe
  steps, planner fallbacks, and at step 0 the stress perturbations on (if any);
- under ``stress``: ``road/s_seen`` and ``gap/seen``, S as the planner saw it (observation noise), and
  ``accel/ego_planned``, what the planner asked for before the actuation's delay, lag and brakes.

A default blueprint lays these out so the viewer opens ready to read.

A paired recording (``PairedRecording``) holds several planners on the same episode in one file:
the road once with S once (S does not react to the ego, so it is the same S) and each planner's ego
in its own colour; each planner's series under its config name (``speed/<name>``, ``gap/actual/<name>``,
``gap/worst_case/<name>``, ``accel/<name>``), its reasoning under ``prediction/<name>/...`` and
``planner/<name>/...``, and the events of all, each prefixed with the planner.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from spap.config.schema import ScenarioConfig, StressConfig, stress_changes
from spap.network import diverge_position_m, road_length_m
from spap.planners.base import Diagnostics, Planner
from spap.planners.rollout import SEnvelope, plan_path, s_envelope
from spap.planners.safety import NO_CONFLICT_GAP_M
from spap.scenario.lanes import EGO_LANE, RAMP_LANE
from spap.scenario.spec import NO_STRESS, EpisodeSpec
from spap.scenario.state import State, VehicleState

LANE_DRAW_M = 12.0  # [m] lane width as drawn: the lateral axis is stretched ~4x so both cars show
EGO_COLOR, S_COLOR = (40, 110, 230), (230, 120, 30)
SAFE_COLOR, UNSAFE_COLOR, UNION_COLOR = (40, 170, 80), (210, 40, 40), (210, 40, 40, 90)
ROUTES = ("p1", "p2", "p3")
TRACK_COLORS = [
    (40, 110, 230),
    (40, 170, 80),
    (150, 60, 200),
    (20, 160, 170),
    (200, 60, 120),
    (120, 120, 40),
]
# [m] the ramp as drawn: (along the road, sideways) from the diverge point
RAMP_DRAW_M = (300.0, 60.0)


def recording_path(directory: Path, planner_name: str, episode: int) -> Path:
    """``directory/<planner>_ep<K>.rrd`` (planner config name, e.g. spap_agg)."""
    return Path(directory) / f"{planner_name}_ep{episode}.rrd"


def lane_y_m(lane: int) -> float:
    """Drawing ordinate of a lane's centre (rerun's 2D y points down): lane 0 on top, the ramp below lane 2."""
    return LANE_DRAW_M * (lane + 0.5)


def _road_view() -> Any:
    import rerun.blueprint as rrb

    return rrb.Spatial2DView(
        origin="road",
        name="road (x: position [m]; lanes drawn 4x wide)",
        visual_bounds=rrb.VisualBounds2D(x_range=[60.0, 560.0], y_range=[-10.0, 60.0]),
    )


def _panels(*contents: Any) -> Any:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        contents[0],
        rrb.TimePanel(timeline="step", play_state="following", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def blueprint() -> Any:
    """The default layout: road on top, time series below, candidates and events at the bottom."""
    import rerun.blueprint as rrb

    return _panels(
        rrb.Vertical(
            _road_view(),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="speed", name="speed [m/s]"),
                rrb.TimeSeriesView(
                    origin="gap", name="gap [m]", axis_y=rrb.ScalarAxis(range=(-40.0, 100.0))
                ),
                rrb.TimeSeriesView(
                    origin="prediction",
                    name="route probabilities",
                    axis_y=rrb.ScalarAxis(range=(0.0, 1.05)),
                ),
                rrb.TimeSeriesView(origin="accel", name="ego acceleration [m/s^2]"),
            ),
            rrb.Horizontal(
                rrb.Spatial2DView(
                    origin="planner", name="candidate actions (x: accel, y: expected speed)"
                ),
                rrb.TextLogView(origin="events", name="events"),
            ),
            row_shares=[2, 2, 1.5],
        )
    )


def paired_blueprint(tracks: list[tuple[str, str]]) -> Any:
    """Several planners side by side: the road, the overlaid series, then each planner's reasoning in a column
    (``tracks``: (config name, display name))."""
    import rerun.blueprint as rrb

    columns = [
        rrb.Vertical(
            rrb.TimeSeriesView(
                origin=f"prediction/{name}",
                name=f"{shown}: route probabilities",
                axis_y=rrb.ScalarAxis(range=(0.0, 1.05)),
            ),
            rrb.Spatial2DView(origin=f"planner/{name}", name=f"{shown}: candidate actions"),
        )
        for name, shown in tracks
    ]
    return _panels(
        rrb.Vertical(
            _road_view(),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="speed", name="speed [m/s]"),
                rrb.TimeSeriesView(
                    origin="gap/actual",
                    name="gap d_S - d_E [m]",
                    axis_y=rrb.ScalarAxis(range=(-40.0, 100.0)),
                ),
                rrb.TimeSeriesView(
                    origin="gap/worst_case",
                    name="worst-case gap of the chosen action [m]",
                    axis_y=rrb.ScalarAxis(range=(0.0, 100.0)),
                ),
                rrb.TimeSeriesView(origin="accel", name="ego acceleration [m/s^2]"),
            ),
            rrb.Horizontal(*columns, rrb.TextLogView(origin="events", name="events")),
            row_shares=[2, 2, 2],
        )
    )


def _open_stream(path: Path, recording_id: str, layout: Any) -> Any:
    import rerun as rr

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("spap", recording_id=recording_id)
    rec.save(str(path), default_blueprint=layout)
    return rec


def log_road(rec: Any, spec: EpisodeSpec, planners: str) -> None:
    """The static parts: lane lines, the ramp, the lane ids, S's speed style and the episode's description."""
    import rerun as rr

    end, diverge = road_length_m(), diverge_position_m()
    w = LANE_DRAW_M
    edges = [[[0.0, w * i], [end, w * i]] for i in range(4)]
    along, side = RAMP_DRAW_M
    ramp = [[[diverge, k * w], [diverge + along, k * w + side]] for k in (3, 4)]
    rec.log("road/lanes", rr.LineStrips2D(edges + ramp, colors=[(160, 160, 160)]), static=True)
    rec.log(
        "road/lane_ids",
        rr.Points2D(
            [[70.0, lane_y_m(lane)] for lane in range(3)],
            radii=0.1,
            labels=[f"lane {lane}" for lane in range(3)],
        ),
        static=True,
    )
    rec.log("speed/s", rr.SeriesLines(colors=[S_COLOR], names=["S"], widths=[2.0]), static=True)
    rec.log(
        "episode",
        rr.TextDocument(
            f"planner {planners}, seed {spec.seed}, episode {spec.episode}: route {spec.route}, q_a {spec.q_a:.2f}, "
            f"p = ({spec.route_probs[0]:.2f}, {spec.route_probs[1]:.2f}, {spec.route_probs[2]:.2f}), "
            f"lane changes at {spec.lane_change_points_m[0]:.1f} m and {spec.lane_change_points_m[1]:.1f} m"
        ),
        static=True,
    )


class EpisodeRecorder:
    """Writes one episode to ``path`` (.rrd); call ``close()`` (or use ``with``) to finish the file.

    Given a ``PairedRecording``'s ``stream``, it writes there instead, under its ``track`` (the planner's
    config name) and in its own ``color``; only the recording's first track logs S.
    """

    def __init__(
        self,
        path: Path,
        spec: EpisodeSpec,
        planner_name: str,
        scenario: ScenarioConfig,
        stream: Any = None,
        track: str | None = None,
        color: tuple[int, int, int] = EGO_COLOR,
        logs_s: bool = True,
        stress: StressConfig = NO_STRESS,
    ) -> None:
        import rerun as rr

        self.rr, self.spec, self.scenario, self.stress = rr, spec, scenario, stress
        self.path = Path(path)
        self.track, self.color, self.logs_s, self.planner_name = track, color, logs_s, planner_name
        self.owns_stream = stream is None
        self.rec = (
            stream
            if stream is not None
            else _open_stream(
                self.path, f"{planner_name}_seed{spec.seed}_ep{spec.episode}", blueprint()
            )
        )
        self._previous: State | None = None
        self._feasible: np.ndarray | None = None
        self._decided: int | None = None  # the route once it is the only feasible one
        if self.owns_stream:
            log_road(self.rec, spec, planner_name)
        paired = track is not None
        self._style(
            {
                "speed/ego": (color, planner_name if paired else "ego"),
                "accel/ego": (color, planner_name if paired else "commanded"),
                "gap/actual": (
                    color if paired else (230, 230, 230),
                    planner_name if paired else "d_S - d_E",
                ),
            }
        )

    def _entity(self, path: str) -> str:
        """Where ``path`` (an entity of a single planner's recording) goes in this recorder's track."""
        if self.track is None:
            return path
        head, _, tail = path.partition("/")
        if path in ("speed/ego", "accel/ego"):
            return f"{head}/{self.track}"
        if head in ("prediction", "planner"):
            return f"{head}/{self.track}/{tail}"
        return f"{path}/{self.track}"  # road/ego, road/union, road/plan, gap/actual, gap/worst_case

    def _log(self, path: str, value: Any) -> None:
        self.rec.log(self._entity(path), value)

    def _style(self, series: dict[str, tuple[tuple[int, int, int], str]]) -> None:
        for path, (color, name) in series.items():
            self.rec.log(
                self._entity(path),
                self.rr.SeriesLines(colors=[color], names=[name], widths=[2.0]),
                static=True,
            )

    def on_step(self, state: State, ego_accel_mps2: float, planner: Planner) -> None:
        """Log one step (``ego_accel_mps2`` is NaN on the final state: no decision there)."""
        rr, rec = self.rr, self.rec
        rec.set_time("step", sequence=state.step)
        rec.set_time("sim_time", duration=state.step * self.scenario.step_s)
        length = self.scenario.vehicle_length_m
        height = 0.6 * LANE_DRAW_M
        label = "E" if self.track is None else self.planner_name
        self._log(
            "road/ego",
            rr.Boxes2D(
                centers=[[state.ego_d - length / 2, lane_y_m(state.ego_lane)]],
                sizes=[[length, height]],
                colors=[self.color],
                labels=[label],
            ),
        )
        if self.logs_s:
            for number, vehicle in enumerate(state.vehicles, start=1):
                self._log_surrounding("s" if number == 1 else f"s{number}", vehicle)
        self._log("speed/ego", rr.Scalars(state.ego_v))
        self._log("gap/actual", rr.Scalars(state.gap_m))
        if np.isfinite(ego_accel_mps2):
            self._log_stressed(planner)
            self._log("accel/ego", rr.Scalars(ego_accel_mps2))
            self._log_planner(state, Diagnostics.of(planner.diagnostics))
        self._log_events(state, planner)
        self._previous = state

    def _log_surrounding(self, name: str, vehicle: VehicleState) -> None:
        """A surrounding vehicle's box on the road (``road/<name>``, along the drawn ramp once on it) and its
        speed (``speed/<name>``); S is ``s``, vehicles 2..K ``s2``.. ``sK``."""
        rr, length = self.rr, self.scenario.vehicle_length_m
        indicator = " >" if vehicle.indicating_right else ""
        on_ramp_m = (
            max(vehicle.d_m - diverge_position_m(), 0.0) if vehicle.lane == RAMP_LANE else 0.0
        )
        y_m = lane_y_m(vehicle.lane) + on_ramp_m * RAMP_DRAW_M[1] / RAMP_DRAW_M[0]
        self.rec.log(
            f"road/{name}",
            rr.Boxes2D(
                centers=[[vehicle.d_m - length / 2, y_m]],
                sizes=[[length, 0.6 * LANE_DRAW_M]],
                colors=[S_COLOR],
                labels=[f"{name.upper()} lane {vehicle.lane}{indicator}"],
            ),
        )
        self.rec.log(f"speed/{name}", rr.Scalars(vehicle.v_mps))

    def _log_planner(self, state: State, diagnostics: Diagnostics) -> None:
        rr = self.rr
        for name, value in diagnostics.scalars.items():  # any planner's own series (spap.api)
            self._log(f"planner/scalars/{name}", rr.Scalars(float(value)))
        if diagnostics.notes:
            self.rec.log("events", rr.TextLog(self._event(str(diagnostics.notes)), level="INFO"))
        adapted = diagnostics.adapted
        if adapted is None:
            return
        if self._feasible is None:  # first decision of a planner with a prediction
            paired = self.track is not None
            self._style(
                {
                    "gap/worst_case": (
                        self.color if paired else UNSAFE_COLOR,
                        self.planner_name if paired else "MinGap of the chosen action",
                    ),
                    "prediction/p1": ((120, 200, 255), "p1'"),
                    "prediction/p2": ((255, 200, 60), "p2'"),
                    "prediction/p3": ((180, 120, 255), "p3'"),
                }
            )
        for name, p in zip(ROUTES, adapted.probs):
            self._log(f"prediction/{name}", rr.Scalars(float(p)))
        self._feasible = adapted.feasible
        evaluation = diagnostics.evaluation
        window = diagnostics.conflict_window
        envelope = None
        if window is not None:
            envelope = s_envelope(state.s_d, state.s_v, adapted.s_box, self.scenario, window.steps)
            self._log_union(window, envelope)
        for number, (vehicle, (other, other_window)) in enumerate(
            zip(state.others, diagnostics.traffic), start=2
        ):  # vehicles 2..K: their route probabilities and union sets
            for name, p in zip(ROUTES, other.probs):
                self._log(f"prediction/s{number}/{name}", rr.Scalars(float(p)))
            if other_window is not None:
                self._log_union(
                    other_window,
                    s_envelope(
                        vehicle.d_m, vehicle.v_mps, other.s_box, self.scenario, other_window.steps
                    ),
                    f"s{number}",
                )
        if evaluation is not None and diagnostics.index is not None:
            chosen = diagnostics.index
            self._log(
                "gap/worst_case",
                rr.Scalars(float(min(evaluation.min_gap_m[chosen], NO_CONFLICT_GAP_M))),
            )
            colors = [SAFE_COLOR if ok else UNSAFE_COLOR for ok in evaluation.safe]
            radii = [0.12 if i == chosen else 0.05 for i in range(len(evaluation.actions))]
            self._log(
                "planner/candidates",
                rr.Points2D(
                    np.column_stack([evaluation.actions, evaluation.expected_reward]),
                    colors=colors,
                    radii=radii,
                ),
            )
        plan = diagnostics.plan
        if plan is not None:
            path = plan_path(state.ego_d, state.ego_v, plan.accels_mps2, self.scenario.step_s)
            self._log(
                "road/plan",
                rr.LineStrips2D(
                    [
                        np.column_stack(
                            [path, np.full_like(path, lane_y_m(EGO_LANE) + 0.3 * LANE_DRAW_M)]
                        )
                    ],
                    colors=[self.color],
                    radii=0.15,
                ),
            )
            # the chosen plan's smallest clearance over the conflict window, as its planner measured it
            gap = min(float(getattr(plan, "min_gap_m", np.inf)), NO_CONFLICT_GAP_M)
            self._log("gap/worst_case", rr.Scalars(gap))
            plans = diagnostics.plans  # MPC's feasible branches, best (chosen) first
            self._log(
                "planner/candidates",
                rr.Points2D(
                    [[p.accels_mps2[0], -p.cost] for p in plans],
                    colors=[SAFE_COLOR] * len(plans),
                    radii=[0.12] + [0.05] * (len(plans) - 1),
                    labels=[p.branch for p in plans],
                ),
            )

    def _log_union(self, window: Any, envelope: SEnvelope, vehicle: str = "s") -> None:
        """A surrounding vehicle's possible positions while it may be in the ego's lane (its union set, over its
        envelope), as one strip: ``road/union`` for S, ``road/union_s2``.. for vehicles 2..K."""
        rr = self.rr
        entity = "road/union" if vehicle == "s" else f"road/union_{vehicle}"
        if window.empty:
            self._log(entity, rr.Clear(recursive=False))
            return
        first, last = window.horizon_steps()
        y = lane_y_m(EGO_LANE)
        label = f"{vehicle.upper()} may be here" + (
            "" if self.track is None else f" ({self.planner_name})"
        )
        start_m = float(envelope.d_low_m[first]) - self.scenario.vehicle_length_m
        self._log(
            entity,
            rr.LineStrips2D(
                [[[start_m, y], [float(envelope.d_high_m[last]), y]]],
                radii=0.45 * LANE_DRAW_M,
                colors=[UNION_COLOR],
                labels=[label],
            ),
        )

    def _log_stressed(self, planner: Planner) -> None:
        """What the planner saw of S and asked for, where ``stress`` makes them differ from the truth."""
        rr, seen = self.rr, planner.last_state
        if self.stress.observes_noise and seen is not None:
            length = self.scenario.vehicle_length_m
            self._log(
                "road/s_seen",
                rr.Boxes2D(
                    centers=[[seen.s_d - length / 2, lane_y_m(seen.s_lane)]],
                    sizes=[[length, 0.6 * LANE_DRAW_M]],
                    colors=[(*S_COLOR, 90)],
                    labels=["S as seen"],
                ),
            )
            self._log("gap/seen", rr.Scalars(seen.gap_m))
        if self.stress.bends_actuation:
            self._log("accel/ego_planned", rr.Scalars(planner.last_accel_mps2))

    def _stress_event(self) -> str | None:
        """The perturbations on in this episode's run, or None."""
        if not self.stress.active:
            return None
        keys = [f"{k}={v}" for k, v in stress_changes(vars(self.stress)).items()]
        return "stress (the theorem's assumptions bent): " + ", ".join(keys)

    def _log_events(self, state: State, planner: Planner) -> None:
        rr, rec, before = self.rr, self.rec, self._previous
        events = []
        stressed = self._stress_event() if before is None else None
        if stressed is not None:
            events.append(("WARN", stressed))
        if before is not None and state.s_lane != before.s_lane and self.logs_s:
            events.append(
                (
                    "INFO",
                    "S leaves by the ramp"
                    if state.s_lane == RAMP_LANE
                    else f"S changes lane {before.s_lane} -> {state.s_lane} at {before.s_d:.1f} m",
                )
            )
        if state.is_unsafe(self.scenario.min_gap_m):
            gaps = [
                (abs(v.d_m - state.ego_d), number)
                for number, v in enumerate(state.vehicles, start=1)
                if v.lane == state.ego_lane
            ]
            gap, number = min(gaps)
            name = "S" if number == 1 else f"S{number}"
            events.append(("ERROR", f"unsafe: |d_E - d_{name}| = {gap:.2f} m < d_m"))
        if self._feasible is not None and self._feasible.sum() == 1 and self._decided is None:
            self._decided = int(np.flatnonzero(self._feasible)[0]) + 1
            events.append(("INFO", f"route decided: only route {self._decided} is still possible"))
        if Diagnostics.of(planner.diagnostics).fallback:
            events.append(("WARN", "planner fallback: no action judged safe"))
        for level, text in events:
            rec.log("events", rr.TextLog(self._event(text), level=level))

    def _event(self, text: str) -> str:
        return text if self.track is None else f"{self.planner_name}: {text}"

    def close(self) -> None:
        """Write the footer (rerun does it on disconnect); a paired recording's own close does it for its tracks."""
        if self.owns_stream:
            self.rec.disconnect()

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class PairedRecording:
    """Several planners on the same episode in one file (``tracks``: (config name, display name) each).

    ``track(i)`` is the recorder of the i-th planner: run its episode with it as the step hook, then the next.
    """

    def __init__(
        self, path: Path, spec: EpisodeSpec, tracks: list[tuple[str, str]], scenario: ScenarioConfig
    ) -> None:
        self.path, self.spec, self.tracks, self.scenario = Path(path), spec, tracks, scenario
        names = " vs ".join(shown for _, shown in tracks)
        self.rec = _open_stream(
            self.path,
            f"paired_{'_'.join(n for n, _ in tracks)}_seed{spec.seed}_ep{spec.episode}",
            paired_blueprint(tracks),
        )
        log_road(self.rec, spec, names)

    def track(self, index: int, stress: StressConfig = NO_STRESS) -> EpisodeRecorder:
        """The recorder of planner ``index``'s track (its run's ``stress``, if any)."""
        name, shown = self.tracks[index]
        return EpisodeRecorder(
            self.path,
            self.spec,
            shown,
            self.scenario,
            stream=self.rec,
            track=name,
            color=TRACK_COLORS[index % len(TRACK_COLORS)],
            logs_s=index == 0,
            stress=stress,
        )

    def close(self) -> None:
        self.rec.disconnect()

    def __enter__(self) -> PairedRecording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
