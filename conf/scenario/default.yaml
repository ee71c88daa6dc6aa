# The highway scenario. Paper facts first; the rest are our choices (docs/parameters.md).
defaults:
  - scenario_schema

episode_s: 12.0            # [s] paper: Sec. IV, the horizon of each simulation
step_s: 0.1                # [s] paper: simulation and control step
speed_limit_mps: 30.0      # [m/s] paper: Sec. IV, the highway speed limit
desired_speed: 25.0        # [m/s] paper: S's v_d and the IDM desired speed
route_probs: null          # (p1, p2, p3); null = Dirichlet-sampled per episode (Table I)
route_prob_concentration: 1.0  # [-] ours: Dirichlet(1,1,1) = uniform over the simplex
min_gap_m: 10.0            # [m] ours: d_m, two car lengths front to front
vehicle_length_m: 5.0      # [m] ours: a passenger car
ego_accel_min_mps2: -6.0   # [m/s^2] ours: a_min, firm braking on dry asphalt
ego_accel_max_mps2: 2.5    # [m/s^2] ours: a_max, brisk highway acceleration
ego_start_m: 100.0         # [m] ours: room behind the ego on the approach edge
ego_speed0_mps: [24.0, 26.0]   # [m/s] ours: the ego cruises near v_d
s_gap0_m: [20.0, 70.0]     # [m] ours: calibrated; S starts ahead (IDM3 100% safe), and from 15 m MPC+agg out-runs SPAP (docs/scenario.md)
s_speed0_mps: [15.0, 25.0] # [m/s] ours: S starts at or below v_d and speeds up to it
s_speed_gain_per_s: 0.5    # [1/s] ours: S's phi = k (v_d - v), a 2 s time constant
s_accel_min_mps2: -3.0     # [m/s^2] ours: S's comfortable braking
s_accel_max_mps2: 2.0      # [m/s^2] ours: S's comfortable acceleration
s_speed_gain_box_per_s: null  # [1/s] ours: null, S's gain is s_speed_gain_per_s; [low, high]: drawn per episode, the planners know the box (scenario=uncertain_speed)
s_accel_max_box_mps2: null    # [m/s^2] ours: null, S's a_max is s_accel_max_mps2; [low, high]: drawn per episode, the planners know the box (scenario=uncertain_speed)
lc0_offset_m: 0.0          # [m] ours: S indicates right from its start (d_lc^0 = d_S(0))
lc_aggr_coeff_m: -15.0     # [m] ours: d_a < 0, an aggressive driver changes 15 m sooner
lc_const_m: 50.0           # [m] ours: d_c, two seconds of travel at v_d
lc_noise_halfwidth_m: 10.0 # [m] ours: d_n ~ U[-10, 10], bounded so a prediction can be conservative
vehicles: 1                # [-] ours: K surrounding vehicles; 1 is the paper's scenario (scenario=traffic: several, docs/traffic.md)
traffic_gap0_m: [20.0, 120.0] # [m] ours: with vehicles > 1, where vehicles 2..K start ahead of the ego (conf/scenario/traffic.yaml)
traffic_clearance_m: 2.0   # [m] ours: with vehicles > 1, slack above d_m between the surrounding vehicles' modelled paths
traffic_draws_max: 1000    # [-] ours: with vehicles > 1, tries at a start that keeps a vehicle clear of the earlier ones
