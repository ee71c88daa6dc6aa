# @package _global_
# python -m pipelines.table1: Table I, every planner on the same episodes (paper Sec. IV).
defaults:
  - /table1_schema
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

planners: [idm1, idm2, idm3, mpc, mpc_agg, spap, spap_agg]   # rows, in the paper's order
episodes: 10000  # [episodes] paper: 10,000 simulations per row
seed: 0          # root seed: episode K of every row draws from SeedSequence([seed, K])
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO (this machine has 2 cores)
progress: true   # progress bar on stderr, one per row
record: unsafe   # rerun recordings of each row's unsafe episodes (rows/<planner>/recordings)
record_cap: 20   # [files] ours: at most 20 recordings per row for record=unsafe
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: table1   # its log file (table1.log) and run folder (outputs/table1/<time>)
