# True route probabilities and the true support of the lane-change gaps (default).
_target_: spap.prediction.model.PaperPrediction
name: oracle
prob_noise_sigma: 0.0     # [-] no perturbation
support_scale: 1.0        # [-] the true support
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
