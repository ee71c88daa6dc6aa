# Support of the lane-change gaps narrower than the truth: NOT conservative, so Theorem 3.1 does not apply.
_target_: spap.prediction.model.PaperPrediction
name: overconfident
prob_noise_sigma: 0.0     # [-] the true probabilities
support_scale: 0.2        # [-] ours: gap support at 20 % of its width about its centre, clearly not conservative
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
