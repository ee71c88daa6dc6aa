# S drivers' aggressiveness q_a ~ U[-1, 1] (default); "+agg" planners are told each driver's q_a.
defaults:
  - aggressiveness_schema

name: uniform
q_min: -1.0   # [-] paper: q_a in [-1, 1]
q_max: 1.0    # [-] paper: q_a in [-1, 1]
