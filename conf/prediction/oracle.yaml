# True route probabilities and the true support of the lane-change gaps (default).
defaults:
  - prediction_schema

name: oracle
prob_noise_sigma: 0.0     # [-] no perturbation
support_scale: 1.0        # [-] the true support
