# amplitude [rad/s^2] on [t_on, t_off) [s]; t_off: .inf makes it a step.
defaults:
  - base_pulse
  - _self_
amplitude: [2.0, 2.0]
t_on: 5.0
t_off: 6.0
