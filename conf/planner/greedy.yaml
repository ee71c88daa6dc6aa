# Worst-case greedy (ours, an ablation): SPAP's SafetyEval, then the largest safe action; no probabilities or samples.
_target_: spap.planners.greedy.GreedyPlanner
name: greedy
display_name: Greedy
accel_step_mps2: 0.5       # [m/s^2] ours: SPAP's delta_a, so both choose from the same 18 actions
horizon_s: 8.0             # [s] ours: SPAP's SafetyEval horizon
safety_threshold_m: ${scenario.min_gap_m}  # [m] ours: delta_d_s = d_m, as for SPAP
