# x_d = [1.4 sin(0.5 t), 1.4 cos(0.5 t)] [rad] (Section 4).
defaults:
  - base_sinusoid
  - _self_
amplitude: [1.4, 1.4]
omega: [0.5, 0.5]
phase: [0.0, 1.5707963267948966]
