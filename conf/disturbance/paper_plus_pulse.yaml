# The paper's d = [1.5 + 0.3 sin t, 1.8 + 0.9 cos t] [rad/s^2] plus a pulse
# pulse_magnitude * pulse_direction [rad/s^2] on [t_on, t_off) [s], all times scale.
# Default: pitch pushed down for 1 s around t = 3 pi ~ 9.42 s, where the paper's
# envelope is narrowest (ka_1 = xd_1 - lower_1 = 1.1 + sin(t/2) = 0.1 rad).
defaults:
  - base_sinusoid_plus_pulse
  - _self_
t_on: 8.92477796076938     # 3 pi - 0.5
t_off: 9.92477796076938    # 3 pi + 0.5
