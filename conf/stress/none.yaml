# No perturbation: S observed exactly, the acceleration applied as planned, S inside its model (the
# theorem's assumptions). Each key is ours, off at 0 (docs/stress.md); python -m pipelines.stress sweeps them.
defaults:
  - stress_schema

name: none
observation_noise: uniform   # [-] ours: law of the noise on S's observed d_S and v_S: uniform (U[-b, b]) or gaussian (N(0, b^2))
s_position_noise_m: 0.0      # [m] ours: b of S's observed position (the planners see it; the metrics use the truth)
s_speed_noise_mps: 0.0       # [m/s] ours: b of S's observed speed
actuation_delay_steps: 0     # [steps] ours: the ego applies what it planned this many control steps before (0 m/s^2 before the first)
actuation_lag_s: 0.0         # [s] ours: first-order lag of the applied acceleration, time constant tau (0: none)
braking_shortfall_mps2: 0.0  # [m/s^2] ours: the ego's actual a_min is this far above the a_min the planners assume
lc_noise_excess_m: 0.0       # [m] ours: S's lane-change noise half-width beyond the prediction's bound d_n
q_a_excess: 0.0              # [-] ours: S's q_a drawn from [q_min - e, q_max + e]; "+agg" planners are told it clipped to [-1, 1]
s_brake_mps2: 0.0            # [m/s^2] ours: S brakes this hard once per episode, against its speed law
s_brake_duration_s: 2.0      # [s] ours: for this long, from a start drawn per episode (its own stream)
