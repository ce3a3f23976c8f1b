# A constant set point [rad].
defaults:
  - base_constant
  - _self_
value: [0.3, 0.5]
