# True support, but p_i = 1/3 for every route.
_target_: spap.prediction.model.PaperPrediction
name: uniform
prob_noise_sigma: 0.0     # [-] unused: p_i = 1/3
support_scale: 1.0        # [-] the true support
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
adapt_s_speed: false      # [-] ours: off as in the paper (Adapt reads S's position and lane); true narrows S's speed-parameter box from its observed acceleration (scenario=uncertain_speed; the realistic ablation)
s_accel_tolerance_mps2: 0.01  # [m/s^2] ours: adapt_s_speed only: how exactly S's acceleration is observed (a speed sensor to 1 mm/s over 0.1 s)
