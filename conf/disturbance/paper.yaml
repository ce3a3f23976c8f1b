# d = [1.5 + 0.3 sin t, 1.8 + 0.9 cos t] [rad/s^2] (Section 4), times scale:
# the defaults of heli_cli/config/schema.py: SinusoidDisturbanceConfig.
defaults:
  - base_sinusoid
  - _self_
