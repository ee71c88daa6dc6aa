# python -m pipelines.sweep: one planner over `episodes` episodes.
defaults:
  - sweep_schema
  - scenario: default
  - planner: spap
  - prediction: oracle
  - aggressiveness: uniform
  - stress: none   # perturbations of the theorem's assumptions (docs/stress.md)
  - backend: loky
  - tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - debug: null   # debug=smoke shrinks the run (conf/debug/smoke.yaml)
  - hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override hydra/job_logging: spap

episodes: 1000   # [episodes] ours: ids 0 .. episodes-1 (the paper uses 10,000 per row)
seed: 0          # root seed: episode K draws from SeedSequence([seed, K])
n_jobs: 2        # [processes] ours: worker processes, each with its own SUMO (this machine has 2 cores)
progress: true   # progress bar on stderr
record: unsafe   # rerun recordings in recordings/: unsafe | none | all | [3, 17]
record_cap: 20   # [files] ours: at most 20 recordings for record=unsafe, so a sweep never writes thousands
resume: false    # true: finish an interrupted sweep in the same hydra.run.dir (same settings required)
on_failure: stop   # a planner or kernel raising on an episode stops the run; carry_on: record it, go on

hydra:
  job:
    name: sweep   # its log file (sweep.log) and run folder (outputs/sweep/<time>)
