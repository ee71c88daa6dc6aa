# Route probabilities smoothed towards uniform (an example plugin); the true lane-change gap support.
_target_: spap_examples.predictions.SmoothedPrediction
name: smoothed
smoothing: 0.5             # [-] p = 0.5 p_true + 0.5 / 3
