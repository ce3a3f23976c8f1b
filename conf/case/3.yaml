# @package _global_
# Case 3 (Section 4.3): eq. (52) without saturation handling, TVBLF kept,
# c11 = 10, c12 = 18, c2 = diag(20, 20), j = 0.5, plant input not saturated.
defaults:
  - override /controller: no_sat_comp
controller:
  c1: [10.0, 18.0]
  c2: [20.0, 20.0]
saturation:
  enabled: false
