# True support, route probabilities perturbed per episode: p_i * exp(sigma * N(0, 1)), renormalised.
_target_: spap.prediction.model.PaperPrediction
name: noisy
prob_noise_sigma: 0.5     # [-] ours: a factor of ~1.6 either way at one sigma, clearly wrong but not absurd
support_scale: 1.0        # [-] the true support
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
