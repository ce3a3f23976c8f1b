# @package _global_
# Case 2 (Section 4.2): as Case 1 without the output constraint (quadratic V1),
# plant input saturated at +-24 V.
defaults:
  - override /controller: no_blf
