# @package _global_
# python -m pipelines.uncertain_speed: paired measurements with S's speed uncertain (ours; the paper
# has no such experiment). Every variant runs on the same episodes (same seed) at each reward horizon.
# Box width w scales the uncertain_speed box about the default scenario's fixed S (gain 0.5 1/s, a_max 2 m/s^2):
# gain [0.5 - 0.4 w, 0.5 + 1.5 w], a_max [2 - 1.5 w, 2 + 1 w]; w = 0 is the default scenario, w = 1 the full box.
defaults:
  - /uncertain_speed_schema
  - /scenario: uncertain_speed
  - /prediction: oracle
  - /aggressiveness: uniform
  - /stress: none
  - /backend: loky
  - /tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - /debug: null   # debug=smoke shrinks the run (conf/debug/smoke.yaml)
  - /hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override /hydra/job_logging: spap

scenario:
  route_probs: [0.4, 0.4, 0.2]   # [-] paper Table II's p: the N_s comparison is Table II's question

# Rows: name -> {planner: NAME, prediction: NAME, prediction_keys: {KEY: V}, scenario_keys: {KEY: V}, label, planner keys}.
variants:
  n10_w0: {planner: spap, n_samples: 10, scenario_keys: {s_speed_gain_box_per_s: null, s_accel_max_box_mps2: null}, label: SPAP N_s=10 w=0}
  n50_w0: {planner: spap, n_samples: 50, scenario_keys: {s_speed_gain_box_per_s: null, s_accel_max_box_mps2: null}, label: SPAP N_s=50 w=0}
  n10_w25: {planner: spap, n_samples: 10, scenario_keys: {s_speed_gain_box_per_s: [0.4, 0.875], s_accel_max_box_mps2: [1.625, 2.25]}, label: SPAP N_s=10 w=0.25}
  n50_w25: {planner: spap, n_samples: 50, scenario_keys: {s_speed_gain_box_per_s: [0.4, 0.875], s_accel_max_box_mps2: [1.625, 2.25]}, label: SPAP N_s=50 w=0.25}
  n10_w50: {planner: spap, n_samples: 10, scenario_keys: {s_speed_gain_box_per_s: [0.3, 1.25], s_accel_max_box_mps2: [1.25, 2.5]}, label: SPAP N_s=10 w=0.5}
  n50_w50: {planner: spap, n_samples: 50, scenario_keys: {s_speed_gain_box_per_s: [0.3, 1.25], s_accel_max_box_mps2: [1.25, 2.5]}, label: SPAP N_s=50 w=0.5}
  n10_w100: {planner: spap, n_samples: 10, label: SPAP N_s=10 w=1}
  spap: {planner: spap, label: SPAP}
  spap_uniform: {planner: spap, prediction: uniform, label: SPAP (uniform p)}
  spap_narrowing: {planner: spap, prediction_keys: {adapt_s_speed: true}, label: SPAP (Adapt narrows the box)}
  mpc: {planner: mpc, label: MPC}
  mpc_agg: {planner: mpc_agg, label: MPC+agg}
reward_horizons_s: [1.0, 3.0, 8.0]   # [s] ours: the calibrated 1 s and the two where the samples matter most
selected_variants: []   # [-] ours: run only these variants (empty: all); comparisons of the others are left out
comparisons:   # [A, B]: A - B on the same episodes, at each reward horizon
  - [n50_w0, n10_w0]
  - [n50_w25, n10_w25]
  - [n50_w50, n10_w50]
  - [spap, n10_w100]
  - [spap, spap_uniform]
  - [spap, mpc]
  - [spap, mpc_agg]
  - [spap_narrowing, spap]
episodes: 1000   # [episodes] ours: per row (32 rows); paired differences of N_s = 50 - 10 to about +-0.03 m/s
seed: 0          # root seed: episode K of every row draws from SeedSequence([seed, K])
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO
progress: true   # progress bar on stderr, one per row
record: none     # rerun recordings: none (replay any episode of rows/...)
record_cap: 20   # [files] at most this many recordings per row for record=unsafe
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: uncertain_speed   # its log file (uncertain_speed.log) and run folder (outputs/uncertain_speed/<time>)
