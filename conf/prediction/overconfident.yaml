# Support of the lane-change gaps narrower than the truth: NOT conservative, so Theorem 3.1 does not apply.
defaults:
  - prediction_schema

name: overconfident
prob_noise_sigma: 0.0     # [-] the true probabilities
support_scale: 0.2        # [-] ours: gap support at 20 % of its width about its centre, clearly not conservative
