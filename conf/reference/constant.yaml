# A constant set point [rad], [0.3, 0.5] by default (heli_cli/config/schema.py: ConstantConfig).
defaults:
  - base_constant
  - _self_
