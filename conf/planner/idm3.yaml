# IDM3: follows S whenever it is ahead in any highway lane.
_target_: spap.planners.idm.IdmPlanner
name: idm3
display_name: IDM3
leader_rule: any_lane
desired_speed_mps: ${scenario.desired_speed}  # [m/s] paper: IDM rows stay below v_d = 25
time_headway_s: 1.2        # [s] ours: T, a typical highway headway
standstill_gap_m: 4.0      # [m] ours: s_0 bumper to bumper, a usual IDM value (9 m front to front at standstill)
max_accel_mps2: 1.5        # [m/s^2] ours: IDM a, gentle highway acceleration (Treiber: 1-1.5)
comfortable_decel_mps2: 2.0  # [m/s^2] ours: IDM b, comfortable braking (Treiber: 1.5-2)
accel_exponent: 4.0        # [-] ours: delta, the usual IDM value (Treiber et al.)
