# IDM3: follows S whenever it is ahead in any highway lane.
defaults:
  - idm_schema

_target_: spap.planners.idm.IdmPlanner
name: idm3
display_name: IDM3
leader_rule: any_lane
desired_speed_mps: ${scenario.desired_speed}  # [m/s] paper: IDM rows stay below v_d = 25
time_headway_s: 1.2        # [s] ours: T, a typical highway headway
standstill_gap_m: 4.0      # [m] ours: s_0, bumper to bumper
max_accel_mps2: 1.5        # [m/s^2] ours: IDM a
comfortable_decel_mps2: 2.0  # [m/s^2] ours: IDM b
accel_exponent: 4.0        # [-] the usual IDM delta
