# Traffic: K surrounding vehicles of S's kind share the road with the ego (ours; the paper's future work).
# Each indicates right, takes route 1, 2 or 3 with its own probabilities, its own q_a, lane-change points
# (Eq. 8), start and speed, drawn from a stream of its own; vehicle 1 is the default scenario's S, drawn
# exactly as there. They start in lane 0, where the paper's routes begin, and are placed so that no two
# ever come within d_m in one lane (docs/traffic.md).
defaults:
  - default
  - _self_

vehicles: 3                  # [-] ours: K, the surrounding vehicles (1..8); 3 is the case the report studies
traffic_gap0_m: [20.0, 120.0] # [m] ours: vehicles 2..K start this far ahead of the ego; S's 20-70 m widened until four vehicles always fit in lane 0 (at 90 m, 4% of K = 4 episodes had no start left)
traffic_clearance_m: 2.0     # [m] ours: slack above d_m between the vehicles' modelled paths, so SUMO's rounding cannot bring two within d_m
traffic_draws_max: 1000      # [-] ours: tries at a start before the scenario is called too dense for K vehicles
