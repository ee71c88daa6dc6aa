# Surviving mutants that cannot alter any result (make mutation; docs/testing.md#mutation-testing).
# An entry matches a survivor by module, operator and its line's text before and after the mutation.
- module: spap/scenario/state.py
  operator: core/ReplaceFalseWithTrue
  before: "False  # SUMO reported a collision between E and a surrounding vehicle in this step"
  after: "True  # SUMO reported a collision between E and a surrounding vehicle in this step"
  reason: every State the simulators build (Simulator._snapshot) passes collision; the default serves callers outside spap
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
- module: spap/planners/kernels.py
  operator: core/ReplaceBreakWithContinue
  before: "break"
  after: "continue"
  reason: "in reward_after_reveal's step loop, once ok is False the remaining steps only advance d, v_prev and post, which a follow-up that is not clear discards (the module's other break, taken once a clear follow-up is found, is not equivalent: test_kernels_boundaries kills it)"
- module: spap/planners/fused.py
  operator: core/ReplaceUnaryOperator_USub_UAdd
  before: "best, index = -np.inf, -1"
  after: "best, index = +np.inf, -1"
  reason: best_safe_action's first iteration sets best whatever it starts at (index < 0 holds there), so its start value is never compared
- module: spap/planners/fused.py
  operator: core/ReplaceUnaryOperator_USub_UAdd
  before: "best, index = -np.inf, -1"
  after: "best, index = -np.inf, +1"
  reason: at least one action is safe (choose_action takes its no-safe-action fallback otherwise) and a safe action's phi is finite (its safe follow-up is clear of every sample's entry, so its Omega is a finite Q), so the first safe action met has phi > -inf and sets the index whatever it starts at
- module: spap/planners/kernels.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "bound = v_max_mps if f > 0 else 0.0"
  after: "bound = v_max_mps if f >= 0 else 0.0"
  reason: the two differ only at f = 0, where the speed never ramps (ramp_cap gives the whole horizon), so the bound multiplies zero steps in ego_at and in the summed speeds
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Add_Mul
  before: "rest = max(first, reward_steps + 1)  # the window's steps past the reward horizon"
  after: "rest = max(first, reward_steps * 1)  # the window's steps past the reward horizon"
  reason: with first > R both are first; with first <= R the step R it adds again is already in window_min (the same ego_at, the same clearance) or past the window's end, and min is idempotent
- module: spap/planners/fused.py
  operator: core/ReplaceOrWithAnd
  before: "if ok_low or ok_high or max(gap_low, gap_high) >= crossing_gap_max:"
  after: "if ok_low and ok_high or max(gap_low, gap_high) >= crossing_gap_max:"
  reason: it only sends more actions to the scan of every follow-up, which gives the same safe flag and MinGap as the extreme follow-ups (the module docstring's exact shortcut; test_fused checks both against the plain path), more slowly
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "row = i if entries_m.shape[0] > 1 else 0"
  after: "row = i if entries_m.shape[0] >= 1 else 0"
  reason: with one shared sample set (shape[0] = 1) the branch runs only for i = 0 (its condition), where row = i = 0 either way
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "if comfort_weight_s > 0 and previous_accel == previous_accel:"
  after: "if comfort_weight_s >= 0 and previous_accel == previous_accel:"
  reason: with a weight of 0 the term subtracted is 0 x |a - previous|, which is 0 for the finite actions and a previous acceleration that is not NaN (the condition's second part)
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Lt_GtE
  before: "ascending = ascending and followups[j] < followups[j + 1]"
  after: "ascending = ascending and followups[j] >= followups[j + 1]"
  reason: "the shortcut needs the grid's extreme follow-ups at its two ends, which a non-increasing grid (the only one the mutant calls ascending) has too; an ascending grid it refuses is scanned follow-up by follow-up, with the same safe flags and MinGaps (the shortcut is exact)"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Mul_Add
  before: "first_jump = max(max(v0_mps, v_max_mps) * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "first_jump = max(max(v0_mps, v_max_mps) + step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "for a step of at most 1 s (the scenario's is 0.1 s) v + dt >= v dt, so the bound on a gap's change only grows: S is judged out of reach less often and the full pass runs, giving the same results (the shortcut skips only work whose outcome is known)"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_GtE_Gt
  before: "if ok_low or ok_high or max(gap_low, gap_high) >= crossing_gap_max:"
  after: "if ok_low or ok_high or max(gap_low, gap_high) > crossing_gap_max:"
  reason: it only sends an action whose larger extreme gap equals crossing_gap_max exactly to the scan of every follow-up, which gives the same safe flag and MinGap (the module docstring's exact shortcut), more slowly
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Mul_Add
  before: "gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "gap_jump_max = max(v_max_mps + step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "for a step of at most 1 s v + dt >= v dt, so the bound on a gap's change only grows: the extreme follow-ups decide less often and more actions are scanned follow-up by follow-up, with the same results (the shortcut is exact)"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Sub_Add
  before: "first_jump = max(max(v0_mps, v_max_mps) * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "first_jump = max(max(v0_mps, v_max_mps) * step_s + s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "S's positions never decrease (its speed is >= 0), so its smallest step is >= 0 and the bound only grows: S is judged out of reach less often and the full pass runs, with the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "if entry_uncertain and (i == 0 or entries_m.shape[0] > 1):"
  after: "if entry_uncertain and (i == 0 or entries_m.shape[0] >= 1):"
  reason: with one shared sample set (shape[0] = 1) every action then recomputes the entry steps of that same row, the values the first action computed
- module: spap/planners/kernels.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "if in_window and size < window_min[i, j]:"
  after: "if in_window and size <= window_min[i, j]:"
  reason: when the two are equal the running minimum is set to the value it already holds
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Mul_Add
  before: "crossing_gap_max = 0.5 * gap_jump_max"
  after: "crossing_gap_max = 0.5 + gap_jump_max"
  reason: "a larger bound on a crossing plan's gap only sends more unsafe actions to the scan of every follow-up, which gives the same MinGap (the module docstring's exact shortcut), more slowly"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "by_extremes = ascending and n_f >= 2 and gap_jump_max < 2 * limit_m"
  after: "by_extremes = ascending and n_f >= 2 and gap_jump_max <= 2 * limit_m"
  reason: "to jump over [-delta, delta] a gap must change by more than 2 delta in one step, and gap_jump_max bounds the change with ROUNDING_SLACK_M to spare: at equality no gap can jump the band, so the extreme follow-ups still decide exactly"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "quiet = first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m"
  after: "quiet = first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump >= limit_m"
  reason: "first_jump bounds a gap's change per step with ROUNDING_SLACK_M to spare, so at equality every gap within the reward horizon is still above the threshold and no step there is unsafe: skipping them gives the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "if phi > best or index < 0:"
  after: "if phi > best or index <= 0:"
  reason: best_safe_action runs j from the top action down to 0 and sets index to j, so index is 0 only after the last iteration, where the condition is no longer read
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_GtE_Lt
  before: "by_extremes = ascending and n_f >= 2 and gap_jump_max < 2 * limit_m"
  after: "by_extremes = ascending and n_f < 2 and gap_jump_max < 2 * limit_m"
  reason: "with one follow-up its two extremes are that follow-up, so deciding by them is the scan; with two or more the mutant scans every follow-up, which gives the same results (the shortcut is exact)"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Mul_Div
  before: "gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "gap_jump_max = max(v_max_mps / step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "for a step of at most 1 s v / dt >= v dt, so the bound on a gap's change only grows: the extreme follow-ups decide less often and more actions are scanned follow-up by follow-up, with the same results (the shortcut is exact)"
- module: spap/planners/fused.py
  operator: core/ReplaceTrueWithFalse
  before: "ascending = True"
  after: "ascending = False"
  reason: the extreme follow-ups then never decide and every action is scanned follow-up by follow-up, with the same results (the shortcut is exact), more slowly
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_GtE_Gt
  before: "by_extremes = ascending and n_f >= 2 and gap_jump_max < 2 * limit_m"
  after: "by_extremes = ascending and n_f > 2 and gap_jump_max < 2 * limit_m"
  reason: "the two differ only with exactly two follow-ups, where the scan the mutant makes looks at the same two follow-ups the extremes are, so both give the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "bound[j] = v_max_mps if followups[j] > 0 else 0.0"
  after: "bound[j] = v_max_mps if followups[j] >= 0 else 0.0"
  reason: the two differ only at f = 0, where the speed never ramps (ramp_cap gives the whole horizon), so the bound multiplies zero steps in ego_at
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Add_Mul
  before: "ascending = ascending and followups[j] < followups[j + 1]"
  after: "ascending = ascending and followups[j] < followups[j * 1]"
  reason: a follow-up is never below itself, so the grid is never taken as ascending and every action is scanned follow-up by follow-up, with the same results (the shortcut is exact)
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "ascending = ascending and followups[j] < followups[j + 1]"
  after: "ascending = ascending and followups[j] <= followups[j + 1]"
  reason: a non-decreasing grid still has its extreme follow-ups at its two ends, which is all the shortcut needs (a repeated follow-up is the same plan twice)
- module: spap/planners/fused.py
  operator: core/ReplaceOrWithAnd
  before: "if ok_low or ok_high or max(gap_low, gap_high) >= crossing_gap_max:"
  after: "if ok_low or ok_high and max(gap_low, gap_high) >= crossing_gap_max:"
  reason: it only sends more actions to the scan of every follow-up, which gives the same safe flag and MinGap as the extreme follow-ups (the module docstring's exact shortcut), more slowly
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "return max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M < 2 * limit_m"
  after: "return max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M <= 2 * limit_m"
  reason: "at equality a gap's largest change is 2 delta less the slack, and a gap must change by more than 2 delta to jump over [-delta, delta]: no gap can, so True is as right as False there and the shortcut that asks gives the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Sub_Add
  before: "gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "gap_jump_max = max(v_max_mps * step_s + s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "S's positions never decrease (its speed is >= 0), so its smallest step is >= 0 and the bound only grows: more actions are scanned follow-up by follow-up, with the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Mul_Div
  before: "first_jump = max(max(v0_mps, v_max_mps) * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "first_jump = max(max(v0_mps, v_max_mps) / step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  reason: "for a step of at most 1 s v / dt >= v dt, so the bound only grows: S is judged out of reach less often and the full pass runs, with the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Add_Sub
  before: "rest = max(first, reward_steps + 1)  # the window's steps past the reward horizon"
  after: "rest = max(first, reward_steps - 1)  # the window's steps past the reward horizon"
  reason: with first > R both are first; with first <= R the steps R - 1 and R it adds again are already in window_min (the same ego_at, the same clearance) or outside the window, and min is idempotent
- module: spap/planners/fused.py
  operator: core/ReplaceOrWithAnd
  before: "if not feasible[route] or p == 0:"
  after: "if not feasible[route] and p == 0:"
  reason: "Adapt's p' is 0 for every infeasible route (AdaptedPrediction's contract), so the routes the mutant adds have p = 0 and add 0 x a finite value (a plan's Q) to Omega"
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceBreakWithContinue
  before: "break"
  after: "continue"
  reason: "in traffic_rewards' loop over the vehicles, once a vehicle blocks the follow-up (clear is False) the other vehicles can only leave it False (the loop's other break, taken once a clear follow-up is found, is not equivalent: a later, lower reward would replace the sample's Q)"
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "bound[j] = v_max_mps if followups[j] > 0 else 0.0"
  after: "bound[j] = v_max_mps if followups[j] >= 0 else 0.0"
  reason: a follow-up of 0 never ramps (ramp_cap is the whole horizon when f dt = 0), so ego_at never reads its bound
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "s_rel[k, steps] - position > limit_m and f <= 0 and v_end <= s_v_low_mps[k]"
  after: "s_rel[k, steps] - position >= limit_m and f <= 0 and v_end <= s_v_low_mps[k]"
  reason: "the terminal check runs only for a plan whose MinGap over the window, which holds the horizon's last step, is above the threshold; with a known path that step's clearance is |behind|, so behind equals the threshold only if the MinGap is at most it"
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "position - s_rel[k, steps] > limit_m and f >= 0 and v_end >= s_v_high_mps[k]"
  after: "position - s_rel[k, steps] >= limit_m and f >= 0 and v_end >= s_v_high_mps[k]"
  reason: "the terminal check runs only for a plan whose MinGap over the window, which holds the horizon's last step, is above the threshold; with a known path that step's clearance is |ahead|, so ahead equals the threshold only if the MinGap is at most it"
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "while at > 0 and -plan_reward[i, order[i, at - 1]] > key:"
  after: "while at > 0 and -plan_reward[i, order[i, at - 1]] >= key:"
  reason: it only reorders follow-ups of equal plan reward, and a sample's Q is the reward of the first clear one, the same whichever of the equal ones that is
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True, inline=\"always\")"
  after: "@njit(cache=False, inline=\"always\")"
  reason: the on-disk cache only saves compiling again in a new process; the compiled function is the same
- module: spap/planners/fused_traffic.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "while route < 3 and route_edges[k, route] <= u:  # searchsorted(edges, u, \"right\")"
  after: "while route <= 3 and route_edges[k, route] <= u:  # searchsorted(edges, u, \"right\")"
  reason: "the last edge is the feasible weights' cumulative sum over their sum, the same additions in the same order, so exactly 1.0: a draw in [0, 1) stops by route 3, and the loop never reads past the edges"
- module: spap/planners/daqp_workspace.py
  operator: core/ReplaceComparisonOperator_Lt_LtE
  before: "if set_up < 0:"
  after: "if set_up <= 0:"
  reason: DAQP's setup_daqp returns 1 on success and a negative flag otherwise, never 0
- module: spap/planners/daqp_workspace.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True)"
  after: "@njit(cache=False)"
  reason: caching only spares the next process the compilation; the compiled code is the same
- module: spap/planners/daqp_workspace.py
  operator: core/ReplaceBinaryOperator_Add_Mul
  before: "size = ctypes.sizeof(struct) + _STRUCT_PADDING_BYTES"
  after: "size = ctypes.sizeof(struct) * _STRUCT_PADDING_BYTES"
  reason: a larger zeroed buffer; DAQP reads only the struct at its start
- module: spap/planners/fused.py
  operator: core/ReplaceAndWithOr
  before: "conflicts_weigh = (feasible[1] and probs[1] != 0) or (feasible[2] and probs[2] != 0)"
  after: "conflicts_weigh = (feasible[1] and probs[1] != 0) or (feasible[2] or probs[2] != 0)"
  reason: "the mutant says route 3 weighs more often, so the speeds-only shortcut (quiet) is taken less often; the shortcut is exact, so the full pass gives the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceOrWithAnd
  before: "or not conflicts_weigh"
  after: "and not conflicts_weigh"
  reason: "the mutant takes the speeds-only shortcut (quiet) only when both of its reasons hold, so less often; the shortcut is exact, so the full pass gives the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "(first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)"
  after: "(first >= reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)"
  reason: "quiet's first clause already demands first > reward_steps or no window (first > last); first = reward_steps then means no window, where S out of reach leaves no step of the reward horizon unsafe and none in a window: the full pass finds nothing more"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_LtE
  before: "(first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)"
  after: "(first <= reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)"
  reason: "with quiet's first clause the mutant can only add the case of no window (first > last) with S out of reach, where no step of the reward horizon is unsafe and none is in a window; and it drops windows past the reward horizon from the shortcut, which the full pass evaluates to the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_Gt_GtE
  before: "(first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)"
  after: "(first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump >= limit_m)"
  reason: "first_jump bounds a gap's change per step with ROUNDING_SLACK_M to spare, so at equality every gap within the reward horizon is still above the threshold and no step there is unsafe: skipping them gives the same results"
- module: spap/planners/fused.py
  operator: core/ReplaceTrueWithFalse
  before: "@njit(cache=True, inline=\"always\")"
  after: "@njit(cache=False, inline=\"always\")"
  reason: numba's on-disk cache only saves compile time; the compiled code is the same
- module: spap/planners/fused.py
  operator: core/ReplaceTrueWithFalse
  before: "one_start = True"
  after: "one_start = False"
  reason: "one_start only picks repeated_sum over pairwise_sum of the equal values, which give the same bits (tests/test_fused.py: repeated_sum is numpy's sum of the copies); the flag is set again wherever the samples' starts are computed"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_LtE_Lt
  before: "if values.shape[0] <= _PAIRWISE_BLOCK:"
  after: "if values.shape[0] < _PAIRWISE_BLOCK:"
  reason: "a run of exactly _PAIRWISE_BLOCK values then enters the stack, whose first frame sums a count <= _PAIRWISE_BLOCK with the same _block_sum"
- module: spap/planners/fused.py
  operator: core/ReplaceComparisonOperator_LtE_Lt
  before: "if one_start and n_samples <= _PAIRWISE_BLOCK:"
  after: "if one_start and n_samples < _PAIRWISE_BLOCK:"
  reason: "with exactly _PAIRWISE_BLOCK equal values the mutant sums the copies with pairwise_sum, one block, which repeated_sum reproduces bit for bit (tests/test_fused.py)"
- module: spap/planners/fused.py
  operator: core/ReplaceBinaryOperator_Add_Sub
  before: "gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M"
  after: "gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) - ROUNDING_SLACK_M"
  reason: "to jump the closed band [-delta, delta] a gap must change by more than 2 delta in one step, which the exact bound max(v_max dt - S's smallest step, S's largest step) excludes whenever it is <= 2 delta; the slack covers only the gaps' rounding (~1e-11 m), so a kill needs a gap rounded by 1e-6 m"
- module: spap/planners/fused.py
  operator: core/ReplaceTrueWithFalse
  before: "one_start = True  # every sample enters at the same step: their values are equal"
  after: "one_start = False  # every sample enters at the same step: their values are equal"
  reason: "one_start only picks repeated_sum over pairwise_sum of the equal values, which give the same bits (tests/test_fused.py: repeated_sum is numpy's sum of the copies)"
