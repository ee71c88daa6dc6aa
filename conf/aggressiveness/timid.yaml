# Every S driver is maximally timid (q_a = -1): the longest lane-change gaps.
defaults:
  - aggressiveness_schema

name: timid
q_min: -1.0   # [-] the most timid driver of Eq. 8
q_max: -1.0   # [-]
