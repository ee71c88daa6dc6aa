# @package _global_
# python -m pipelines.mechanism: where SPAP's lead comes from (ours; the paper has no such experiment).
# Paired ablations on the same episodes: route probabilities (true, uniform, noisy), ExpectedReward
# (against the worst-case greedy planner) and MPC's comfort weights, each at every reward horizon.
defaults:
  - /mechanism_schema
  - /scenario: default
  - /prediction: oracle
  - /aggressiveness: uniform
  - /stress: none
  - /backend: loky
  - /tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - /debug: null   # debug=smoke shrinks the run (conf/debug/smoke.yaml)
  - /hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override /hydra/job_logging: spap

# Rows: name -> {planner: NAME, prediction: NAME (default: the experiment's), prediction_keys: {KEY: V},
# label: table name, any planner key}.
variants:
  spap: {planner: spap, label: SPAP}
  spap_uniform: {planner: spap, prediction: uniform, label: SPAP (uniform p)}
  spap_noisy: {planner: spap, prediction: noisy, label: SPAP (noisy p)}
  spap_agg: {planner: spap_agg, label: SPAP+agg}
  spap_agg_uniform: {planner: spap_agg, prediction: uniform, label: SPAP+agg (uniform p)}
  spap_agg_noisy: {planner: spap_agg, prediction: noisy, label: SPAP+agg (noisy p)}
  greedy: {planner: greedy, label: Greedy}
  greedy_agg: {planner: greedy_agg, label: Greedy+agg}
  mpc: {planner: mpc, label: MPC}
  mpc_agg: {planner: mpc_agg, label: MPC+agg}
  mpc_no_comfort: {planner: mpc, accel_weight: 0.0, jerk_weight: 0.0, label: MPC (no comfort)}
  spap_adaptive: {planner: spap, reward_model: adaptive, label: SPAP adaptive Q}
  spap_recourse: {planner: spap, reward_model: recourse, label: SPAP recourse Q}
  spap_recourse_uniform: {planner: spap, reward_model: recourse, prediction: uniform, label: SPAP recourse Q (uniform p)}
  spap_agg_recourse: {planner: spap_agg, reward_model: recourse, label: SPAP+agg recourse Q}
  spap_forget: {planner: spap, reward_horizon_s: 1.0, prediction_keys: {adapt_first_change: false}, label: SPAP (Adapt forgets d_lc^1)}
  mpc_forget: {planner: mpc, prediction_keys: {adapt_first_change: false}, label: MPC (Adapt forgets d_lc^1)}
  spap_shared_q: {planner: spap, reward_horizon_s: 1.0, prediction: shared_q, label: SPAP (gaps share q_a)}
  mpc_shared_q: {planner: mpc, prediction: shared_q, label: MPC (gaps share q_a)}
reward_horizons_s: [1.0, 3.0, 8.0]   # [s] ours: the calibrated 1 s, and two where the samples' entry points matter
selected_variants: []   # [-] ours: run only these variants (empty: all); comparisons of the others are left out
comparisons:   # [A, B]: A - B on the same episodes, at each reward horizon
  - [spap, spap_uniform]
  - [spap, spap_noisy]
  - [spap_agg, spap_agg_uniform]
  - [spap_agg, spap_agg_noisy]
  - [spap, greedy]
  - [spap_agg, greedy_agg]
  - [spap, mpc]
  - [spap, mpc_agg]
  - [spap, mpc_no_comfort]
  - [greedy, mpc]
  - [greedy, mpc_no_comfort]
  - [mpc_no_comfort, mpc]
  - [spap_agg, spap]
  - [mpc_agg, mpc]
  - [spap_adaptive, greedy]
  - [spap_recourse, spap_recourse_uniform]
  - [spap_adaptive, spap]
  - [spap_recourse, spap]
  - [spap_recourse, greedy]
  - [spap_recourse, mpc_agg]
  - [spap_agg_recourse, spap_recourse]
  - [spap, spap_forget]
  - [mpc, mpc_forget]
  - [spap_shared_q, spap]
  - [mpc_shared_q, mpc]
  - [spap_agg, spap_shared_q]
  - [mpc_agg, mpc_shared_q]
readings:   # what docs/reproduction.md reads of this run: [A, B] (A - B) or [A, B, label]; each a comparison above
  probabilities: [spap, spap_uniform]   # the paper's Sec. III-A: SPAP's gain comes from p
  expected_reward: [spap, greedy]       # Alg. 3 over the largest safe action
  agg_gains: [[spap_agg, spap, SPAP], [mpc_agg, mpc, MPC]]   # Sec. IV: +agg is faster
  lead_over_mpc: [spap, mpc]            # the sum of lead_parts
  lead_parts:
    - [spap, greedy, ExpectedReward over the largest safe action (SPAP - Greedy)]
    - [greedy, mpc_no_comfort, the largest safe grid action over MPC without comfort weights]
    - [mpc_no_comfort, mpc, MPC without its comfort weights over MPC]
  reward_horizon: [[spap, spap_uniform], [spap, greedy], [spap, mpc_agg]]
  reward_model:
    - [spap_adaptive, spap, adaptive - sampled]
    - [spap_adaptive, greedy, adaptive - Greedy]
    - [spap_recourse, spap, recourse - sampled]
    - [spap_recourse, spap_recourse_uniform, "recourse, true - uniform p"]
    - [spap_recourse, greedy, recourse - Greedy]
    - [spap_recourse, mpc_agg, recourse - MPC+agg]
    - [spap_agg_recourse, spap_recourse, SPAP+agg recourse - SPAP recourse]
  adapt_first_change: [[spap, spap_forget, SPAP], [mpc, mpc_forget, MPC]]
  shared_q:
    - [spap_shared_q, spap]
    - [mpc_shared_q, mpc]
    - [spap_agg, spap]
    - [spap_agg, spap_shared_q]
    - [mpc_agg, mpc]
    - [mpc_agg, mpc_shared_q]
episodes: 1000   # [episodes] ours: per row; the paired intervals of true - uniform are ~+-0.002 m/s here (39 rows: ~1 h on 2 cores)
seed: 0          # root seed: episode K of every row draws from SeedSequence([seed, K])
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO
progress: true   # progress bar on stderr, one per row
record: none     # rerun recordings: none (the rows are ablations; replay any episode of rows/...)
record_cap: 20   # [files] at most this many recordings per row for record=unsafe
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: mechanism   # its log file (mechanism.log) and run folder (outputs/mechanism/<time>)
