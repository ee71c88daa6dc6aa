# MPC+agg: MPC told each S driver's aggressiveness q_a (narrower union sets).
_target_: spap.planners.mpc.MpcAggPlanner
name: mpc_agg
display_name: MPC+agg
horizon_s: 8.0             # [s] ours: SPAP's horizon, so both face the same look-ahead
block_s: 0.5               # [s] ours: move blocking after the first step; 17 variables instead of 80
accel_weight: 1.0          # [s^2] ours: w_a, comfort: 1 (m/s)^2 of speed error per (m/s^2)^2 of acceleration
jerk_weight: 1.0           # [s^2] ours: w_j, smoothness between consecutive accelerations, same scale
safety_threshold_m: ${scenario.min_gap_m}  # [m] ours: delta_d_s = d_m, as for SPAP
margin_m: 0.05             # [m] ours: extra gap in the constraints that absorbs the solver's tolerance
qp_solver: daqp            # [-] ours: DAQP, dual active set for small dense QPs: the exact optimum, MPC episodes ~3x faster than with osqp (the ADMM alternative)
solver_eps: 1.0e-4         # [-] ours: qp_solver=osqp only: eps_abs = eps_rel; plans are verified within margin_m/2; mean decision 6x below 1e-6, same 300-episode results
solver_max_iter: 20000     # [-] ours: qp_solver=osqp only: iteration cap; converged problems need far fewer
fallback_accel_step_mps2: 0.5  # [m/s^2] ours: grid of the safest-action fallback, SPAP's delta_a
