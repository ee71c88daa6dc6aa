# Worst-case greedy told S's aggressiveness q_a (ours, an ablation beside SPAP+agg).
_target_: spap.planners.greedy.GreedyAggPlanner
name: greedy_agg
display_name: Greedy+agg
accel_step_mps2: 0.5       # [m/s^2] ours: SPAP's delta_a, so both choose from the same 18 actions
horizon_s: 8.0             # [s] ours: SPAP's SafetyEval horizon
safety_threshold_m: ${scenario.min_gap_m}  # [m] ours: delta_d_s = d_m, as for SPAP
