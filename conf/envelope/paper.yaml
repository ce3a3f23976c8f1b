# lower = [-1.1 + 0.4 sin(0.5t), -1.1 + 0.4 cos(0.5t)],
# upper = [2 + 0.6 cos(0.5t), 2 + 0.6 sin(0.5t)] [rad] (Section 4).
defaults:
  - base_sinusoid
  - _self_
lower:
  offset: [-1.1, -1.1]
  amplitude: [0.4, 0.4]
  omega: [0.5, 0.5]
  phase: [0.0, 1.5707963267948966]
upper:
  offset: [2.0, 2.0]
  amplitude: [0.6, 0.6]
  omega: [0.5, 0.5]
  phase: [1.5707963267948966, 0.0]
