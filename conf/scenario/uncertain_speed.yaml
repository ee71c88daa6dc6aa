# The highway scenario with S's longitudinal motion uncertain: its speed gain k and maximum
# acceleration a_max are drawn per episode from a box (their own random stream: every other draw of an
# episode is the default scenario's). The prediction knows the box, not the values (its f_i(w)).
# Why these two: S starts at or below v_d, so its motion is k and a_max (a_min never acts); v_d is a paper fact.
defaults:
  - default
  - _self_

s_speed_gain_box_per_s: [0.1, 2.0]  # [1/s] ours: time constants 0.5-10 s around the default's 2 s; 2 * step_s <= 1 keeps the corners exact
s_accel_max_box_mps2: [0.5, 3.0]    # [m/s^2] ours: from a loaded truck to a brisk car, around the default's 2 m/s^2
