# Support of the lane-change gaps narrower than the truth: NOT conservative, so Theorem 3.1 does not apply.
_target_: spap.prediction.model.PaperPrediction
name: overconfident
prob_noise_sigma: 0.0     # [-] the true probabilities
support_scale: 0.2        # [-] ours: gap support at 20 % of its width about its centre, clearly not conservative
adapt_first_change: true  # [-] ours: Adapt and Traj use where S's first lane change was seen (Sec. III-C); false reads Alg. 2 line 5 literally (Traj gets the unadapted f_i)
adapt_s_speed: false      # [-] ours: off as in the paper (Adapt reads S's position and lane); true narrows S's speed-parameter box from its observed acceleration (scenario=uncertain_speed; the realistic ablation)
s_accel_tolerance_mps2: 0.01  # [m/s^2] ours: adapt_s_speed only: how exactly S's acceleration is observed (a speed sensor to 1 mm/s over 0.1 s)
