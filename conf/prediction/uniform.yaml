# True support, but p_i = 1/3 for every route.
defaults:
  - prediction_schema

name: uniform
prob_noise_sigma: 0.0     # [-] unused: p_i = 1/3
support_scale: 1.0        # [-] the true support
