# True probabilities and support; the two lane-change gaps share S's q_a (Eq. 8), so Adapt narrows the second one.
_target_: spap.prediction.model.PaperPrediction
name: shared_q
prob_noise_sigma: 0.0     # [-] the true probabilities
support_scale: 1.0        # [-] the true support
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
