# d = [1.5 + 0.3 sin t, 1.8 + 0.9 cos t] [rad/s^2] (Section 4), times scale.
defaults:
  - base_sinusoid
  - _self_
scale: 1.0
offset: [1.5, 1.8]
amplitude: [0.3, 0.9]
omega: [1.0, 1.0]
phase: [0.0, 1.5707963267948966]
