# @package _global_
# python -m pipelines.figure_p1: Fig. 2, every planner at p = (p1, 0.8 - p1, 0.2) for each p1.
defaults:
  - /figure_p1_schema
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

planners: [idm1, idm2, idm3, mpc, mpc_agg, spap, spap_agg]   # lines of the figure
p1_values: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]     # [-] paper Fig. 2: p1 from 0 to 0.8
p3: 0.2          # [-] paper Fig. 2: p3 = 0.2, p2 = 0.8 - p1
episodes: 1000   # [episodes] ours: per point (9 x 7 x 1,000 = 63,000 episodes, like Table I); +-1.4 points on a 95% safety rate
seed: 0          # root seed: the same episodes at every point and for every planner
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO (this machine has 2 cores)
progress: true   # progress bar on stderr, one per row
record: none     # recordings off: 63 rows; replay any episode afterwards with pipelines.replay
record_cap: 20   # [files] ours: at most 20 recordings per row for record=unsafe
resume: false    # true: finish an interrupted run in the same hydra.run.dir (finished rows are kept)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: figure_p1   # its log file (figure_p1.log) and run folder (outputs/figure_p1/<time>)
