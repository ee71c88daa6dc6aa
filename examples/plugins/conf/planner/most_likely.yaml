# Most likely route only (an example plugin): greedy against the most likely route's entries alone.
_target_: spap_examples.planners.MostLikelyRoutePlanner
name: most_likely
display_name: MostLikely
accel_step_mps2: 0.5       # [m/s^2] SPAP's action grid
horizon_s: 8.0             # [s] SPAP's SafetyEval horizon
safety_threshold_m: ${scenario.min_gap_m}  # [m] delta_d_s = d_m, as SPAP
trust_above: 0.0           # [-] trust the most likely route whatever its probability
