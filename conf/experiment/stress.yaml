# @package _global_
# python -m pipelines.stress: where the guarantee ends (ours; the paper has no such experiment).
# Every planner under each perturbation of Theorem 3.1's assumptions, at each size, on the same episodes;
# then SPAP's and MPC's safety threshold raised by a margin at one size of each (docs/stress.md).
defaults:
  - /stress_schema
  - /scenario: default
  - /prediction: oracle
  - /aggressiveness: uniform
  - /stress: none   # the perturbations below are set row by row on top of this
  - /backend: loky
  - /tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - /debug: null   # debug=smoke shrinks the run (conf/debug/smoke.yaml)
  - /hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override /hydra/job_logging: spap

planners: [idm1, idm2, idm3, mpc, mpc_agg, spap, spap_agg]   # the rows of Table I
# name -> {key: the stress key it sizes, sizes: ascending from 0 (0: unperturbed, run once for all),
#          unit, label, set: {other stress keys it fixes}, margin_at: the size its margin rows run at (default: its largest)}
perturbations:
  position_noise_bounded: {key: s_position_noise_m, sizes: [0, 0.5, 1, 2, 4], unit: m, label: "noise on S's observed position, bounded", set: {observation_noise: uniform}}
  position_noise_gaussian: {key: s_position_noise_m, sizes: [0, 0.25, 0.5, 1, 2], unit: m, label: "noise on S's observed position, Gaussian sigma", set: {observation_noise: gaussian}}
  speed_noise_bounded: {key: s_speed_noise_mps, sizes: [0, 0.25, 0.5, 1, 2], unit: m/s, label: "noise on S's observed speed, bounded", set: {observation_noise: uniform}}
  speed_noise_gaussian: {key: s_speed_noise_mps, sizes: [0, 0.25, 0.5, 1, 2], unit: m/s, label: "noise on S's observed speed, Gaussian sigma", set: {observation_noise: gaussian}}
  actuation_delay: {key: actuation_delay_steps, sizes: [0, 1, 2, 3, 5], unit: steps, label: "actuation delay"}
  actuation_lag: {key: actuation_lag_s, sizes: [0, 0.1, 0.2, 0.4, 0.8], unit: s, label: "actuation lag tau"}
  braking_shortfall: {key: braking_shortfall_mps2, sizes: [0, 0.5, 1, 2, 3], unit: m/s^2, label: "braking shortfall"}
  lc_noise_excess: {key: lc_noise_excess_m, sizes: [0, 3, 6, 9, 12], unit: m, label: "lane-change noise beyond its bound"}
  q_a_excess: {key: q_a_excess, sizes: [0, 0.2, 0.4, 0.6, 0.8], unit: "-", label: "q_a beyond [-1, 1]"}
  s_brake: {key: s_brake_mps2, sizes: [0, 1, 2, 4, 6], unit: m/s^2, label: "S braking against its speed law"}
selected_perturbations: []   # [-] ours: run only these perturbations (empty: all)
margin:
  planners: [spap, mpc]      # [-] ours: the planners (of planners) whose safety threshold a margin raises (each needs a safety_threshold_m key)
  margins_m: [1.0, 2.0, 4.0] # [m] ours: above scenario.min_gap_m; each at every perturbation's margin_at size and unperturbed
episodes: 2000   # [episodes] ours: per row, where a 100 % rate's 95 % interval starts at 99.81 % (353 rows with the margins: 2.2 h of sweeps on 2 cores, published)
seed: 0          # root seed: episode K of every row draws from SeedSequence([seed, K])
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO (this machine has 2 cores)
progress: true   # progress bar on stderr, one per row
record: unsafe   # rerun recordings of each row's unsafe episodes: the first place the guarantee broke
record_cap: 5    # [files] ours: at most 5 recordings per row for record=unsafe (353 rows)
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: stress   # its log file (stress.log) and run folder (outputs/stress/<time>)
