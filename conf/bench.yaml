# python -m pipelines.bench: decision and episode times in SUMO, time against N_s, speed-up of two workers.
defaults:
  - bench_schema
  - scenario: default
  - prediction: oracle
  - aggressiveness: uniform
  - stress: none   # perturbations of the theorem's assumptions (docs/stress.md)
  - backend: loky
  - tracking: mlflow   # tracking=none: log nowhere (docs/tracking.md)
  - _self_
  - debug: null   # debug=smoke shrinks the run (conf/debug/smoke.yaml)
  - hydra/run_layout: spap   # where runs go (conf/hydra/run_layout/spap.yaml)
  - override hydra/job_logging: spap

planners: [idm1, idm2, idm3, mpc, mpc_agg, spap, spap_agg]   # planners timed
episodes: 40            # [episodes] ours: per planner, the decision timings in SUMO in one process (4,800 decisions each)
rounds: 4              # [-] ours: interleaved slices of 10 episodes, so a slow spell of a shared machine hits every planner alike (finer slices lower every ratio: docs/benchmarks.md)
n_samples: 50           # [-] N_s of the SPAP rows, the paper's Table II sweet spot
n_samples_values: [10, 25, 50, 100, 200]   # [-] paper Table II: N_s for the time-against-N_s curve
speedup_planner: spap   # planner of the n_jobs = 1 vs 2 comparison
speedup_episodes: 400   # [episodes] ours: long enough that worker start-up is a small part
speedup_repeats: 3      # [-] ours: alternated timings of n_jobs = 1 and 2; the speed-up is the ratio of medians
memory_planner: idm1    # planner of the memory-at-scale sweeps: a cheap one, memory is the point
memory_episodes: [10000, 100000]   # [episodes] ours: sweep sizes whose peak memory is compared (docs/targets.md: flat)
reward_models: [sampled, adaptive, recourse]   # [-] ours: SPAP's reward models timed beside the planners (planner.reward_model)
reward_model_horizons_s: [1.0, 8.0]   # [s] ours: each timed at the calibrated 1 s and the safety horizon's 8 s
uncertain_speed_planners: [spap, spap_agg, mpc, mpc_agg]   # [-] ours: timed again under scenario=uncertain_speed (S's parameters in a box), "NAME uncertain speed"
traffic_planners: [idm1, spap, mpc]   # [-] ours: timed with K surrounding vehicles (scenario=traffic), "NAME K=k"; IDM1 is each K's yardstick
traffic_vehicles: [1, 2, 3, 4]        # [-] ours: the K timed (K = 1 is the default scenario); SPAP's and MPC's decisions at K against K = 1
seed: 0                 # root seed of the timed episodes
n_jobs: 2               # [processes] ours: workers of the memory-at-scale sweeps (the speed-up times 1 and 2)
on_failure: stop        # a planner or kernel raising in one of the bench's sweeps stops it; carry_on: record it, go on
progress: false         # no progress bars inside the timings
record: none            # no recordings inside the timings
record_cap: 0           # [files] no recordings inside the timings

hydra:
  job:
    name: bench   # its log file (bench.log) and run folder (outputs/bench/<time>)
