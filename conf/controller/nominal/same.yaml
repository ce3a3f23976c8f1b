# The controller's nominal model equals the simulated plant (DeltaN = 0).
defaults:
  - base_nominal
  - _self_
