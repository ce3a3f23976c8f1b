# Case 2 controller: as full, with a quadratic V1 = z1'z1/2 instead of the
# barrier: alpha = x_d' - c1 z1 and phi z1 becomes z1.
defaults:
  - full
  - _self_
variant: no_blf
