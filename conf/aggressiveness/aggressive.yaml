# Every S driver is maximally aggressive (q_a = 1): the shortest lane-change gaps.
defaults:
  - aggressiveness_schema

name: aggressive
q_min: 1.0    # [-] the most aggressive driver of Eq. 8
q_max: 1.0    # [-]
