# @package _global_
# python -m pipelines.table2: Table II, SPAP for each N_s at p = (0.4, 0.4, 0.2).
defaults:
  - /table2_schema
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

scenario:
  route_probs: [0.4, 0.4, 0.2]   # [-] paper Table II
planners: [spap]                 # the planner whose N_s is swept (spap or spap_agg)
n_samples_values: [10, 25, 50, 100, 200]   # [-] paper Table II: N_s
episodes: 2000   # [episodes] ours: per N_s; separates the speeds of N_s = 10 and 50 (about 0.1 m/s CI)
timing_episodes: 40  # [episodes] ours: per N_s, timed again in one process, all N_s interleaved: the time cost column
timing_rounds: 4     # [-] ours: interleaved slices, so a slow spell of a shared machine hits every N_s alike
sampling_check_episodes: 100    # [episodes] ours: after the sweeps, how often SPAP's choice depends on its draw (0: skip); about 30 s
sampling_check_reference: 1000  # [-] ours: samples per action of the check's reference SPAP, near the exact expectation
sampling_check_resamples: 20    # [-] ours: subsets of N_s of those samples per decision and N_s
seed: 0          # root seed: the same episodes for every N_s
n_jobs: 2        # [processes] ours: worker processes; the time cost is per step inside one worker
progress: true   # progress bar on stderr, one per row
record: unsafe   # rerun recordings of unsafe episodes (there should be none)
record_cap: 20   # [files] ours: at most 20 recordings per row
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: table2   # its log file (table2.log) and run folder (outputs/table2/<time>)
