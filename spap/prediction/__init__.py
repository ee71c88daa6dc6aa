"""The prediction-planning interface P = {(r_i, p_i, f_i(w_i))} and its adaptation."""
