# Case 3 controller, eq. (52): TVBLF kept, no Dhat, robust term j z2.
defaults:
  - full
  - _self_
variant: no_sat_comp
