# The controller sees the exact state (x1, x2), as in the paper.
defaults:
  - base_sensors
  - _self_
