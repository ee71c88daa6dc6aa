# SPAP: speculative planning with adaptive prediction (paper Alg. 1-3); not told S's aggressiveness.
_target_: spap.planners.spap.SpapPlanner
name: spap
display_name: SPAP
n_samples: 50              # [-] paper: N_s = 50, its Table II sweet spot
accel_step_mps2: 0.5       # [m/s^2] ours: delta_a, 18 actions over [a_min, a_max]
horizon_s: 8.0             # [s] ours: long enough to stop from 30 m/s at a_min or reach 30 m/s from 15
safety_threshold_m: ${scenario.min_gap_m}  # [m] ours: delta_d_s = d_m, so "safe" in Alg. 2 is Eq. 6 with margin
gap_weight_per_s: 0.01     # [1/s] ours: phi = Omega/H + w min(delta_d, cap); breaks ties towards larger gaps
gap_cap_m: 30.0            # [m] ours: beyond 30 m more gap buys nothing in phi
reward_horizon_s: 1.0      # [s] ours: calibrated, horizon of Q; SPAP's speed falls as it grows past 1 s (docs/scenario.md)
samples_per_action: true   # [-] paper: Alg. 1 calls Alg. 3 once per a_t and Alg. 3 draws its N_s samples inside; false shares one set (ours, an ablation)
reward_model: sampled      # [-] paper: Eq. 4 as written, each sample's follow-up knows the sample at once; adaptive and recourse are ours: a sample is known only once Adapt reveals it (docs/reproduction.md)
comfort_weight_s: 0.0      # [s] ours, off so Alg. 1 stays as written: phi pays this (m/s) per (m/s^2) of change from the last action (docs/replay.md: ride comfort)
