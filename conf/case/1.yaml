# @package _global_
# Case 1 (Section 4.1): the full controller, plant input saturated at +-24 V
# (saturation.enabled, the schema's default).
defaults:
  - override /controller: full
