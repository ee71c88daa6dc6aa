# True support, but p_i = 1/3 for every route.
_target_: spap.prediction.model.PaperPrediction
name: uniform
prob_noise_sigma: 0.0     # [-] unused: p_i = 1/3
support_scale: 1.0        # [-] the true support
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
