# amplitude [rad/s^2] on [t_on, t_off) [s]; t_off: .inf makes it a step
# (defaults: heli_cli/config/schema.py: PulseDisturbanceConfig).
defaults:
  - base_pulse
  - _self_
