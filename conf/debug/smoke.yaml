# @package _global_
# debug=smoke: a run small enough for a test or a first try (any key can still be overridden after it).
episodes: 8        # [episodes] ours: enough for every route to appear, a few seconds per planner
n_jobs: 2          # [processes] ours: both cores, so the worker fan-out is exercised too
progress: false    # no progress bars in test logs
record: none       # no recordings unless a test asks for them
