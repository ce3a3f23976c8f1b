# Constant bounds [rad].
defaults:
  - base_constant
  - _self_
lower: [-1.6, -1.6]
upper: [1.6, 1.6]
