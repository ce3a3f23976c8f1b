# Constant bounds [rad], +-1.6 by default (heli_cli/config/schema.py: ConstantBoundsConfig).
defaults:
  - base_constant
  - _self_
