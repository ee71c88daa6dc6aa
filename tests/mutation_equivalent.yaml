# Surviving mutants that cannot alter any result (make mutation; docs/testing.md#mutation-testing).
# An entry matches a survivor by module, operator and its line's text before and after the mutation.
- module: spap/scenario/state.py
  operator: core/ReplaceTrueWithFalse
  before: "@dataclass(frozen=True)"
  after: "@dataclass(frozen=False)"
  reason: nothing in spap assigns to a State's field; freezing only turns such a future bug into an error
- module: spap/scenario/state.py
  operator: core/ReplaceFalseWithTrue
  before: "collision: bool = False  # SUMO reported a collision between E and S in this step"
  after: "collision: bool = True  # SUMO reported a collision between E and S in this step"
  reason: the one State spap builds (Simulator._snapshot) passes collision explicitly; the default serves callers outside spap
- module: spap/scenario/spec.py
  operator: core/ReplaceTrueWithFalse
  before: "@dataclass(frozen=True)"
  after: "@dataclass(frozen=False)"
  reason: nothing in spap assigns to an EpisodeSpec's field (dataclasses.replace makes a new one)
- module: spap/sweep/stats.py
  operator: core/AddNot
  before: "if TYPE_CHECKING:"
  after: "if not TYPE_CHECKING:"
  reason: the guarded import (pandas, for a type hint) only also runs at run time; no value changes
- module: spap/planners/safety.py
  operator: core/ReplaceTrueWithFalse
  before: "@dataclass(frozen=True)"
  after: "@dataclass(frozen=False)"
  reason: nothing in spap assigns to a SafetyResult's or a ConflictWindow's field (both frozen dataclasses on such a line); freezing only turns such a future bug into an error
- module: spap/experiments/claims.py
  operator: core/ReplaceUnaryOperator_USub_UAdd
  before: "bool(all(np.diff(rates) > 0) and rates[-1] < 1.0),"
  after: "bool(all(np.diff(rates) > 0) and rates[+1] < 1.0),"
  reason: the sometimes-unsafe rows are the paper's two (IDM1, IDM2), so rates[1] is rates[-1]
- module: spap/experiments/claims.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "for name in _PAPER.loc[_PAPER[\"final_speed\"] < PAPER_DESIRED_SPEED_MPS, \"planner\"]"
  after: "for name in _PAPER.loc[_PAPER[\"final_speed\"] <= PAPER_DESIRED_SPEED_MPS, \"planner\"]"
  reason: it reads the paper's fixed Table I, where no final speed is exactly v_d = 25 m/s
- module: spap/prediction/adapt.py
  operator: core/ReplaceTrueWithFalse
  before: "@dataclass(frozen=True)"
  after: "@dataclass(frozen=False)"
  reason: nothing in spap assigns to an AdaptedPrediction's field; freezing only turns such a future bug into an error
- module: spap/prediction/adapt.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/kernels.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/fused.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/qp_rows.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/qp_rows.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "bound = v_max_mps if accel_mps2 > 0 else 0.0"
  after: "bound = v_max_mps if accel_mps2 >= 0 else 0.0"
  reason: the two differ only at a = 0, where the speed never ramps (ramp_cap gives the whole horizon) and the bound multiplies zero steps; the viability check asks only for a_max > 0 and a_min < 0
- module: spap/prediction/adapt.py
  operator: core/ReplaceUnaryOperator_USub_UAdd
  before: "self._previous_d = [-np.inf, -np.inf]  # d_S(k-1), d_S(k-2)"
  after: "self._previous_d = [-np.inf, +np.inf]  # d_S(k-1), d_S(k-2)"
  reason: d_S(k-2)'s first value is read only by the first update, which records no lane change (there is no lane before it)
