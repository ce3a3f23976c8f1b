# The controller's nominal model is Table 1 whatever the simulated plant is,
# so `plant.M_o=1.3 controller/nominal=paper` is a model mismatch (DeltaN != 0).
defaults:
  - base_nominal
  - _self_
J_opp: 0.0215
J_oyy: 0.0237
M_o: 1.0750
D_opp: 0.0071
D_oyy: 0.0220
l_o: 0.002
K_opp: 0.022
K_opy: 0.0221
K_oyp: -0.0227
K_oyy: 0.0022
g_o: 9.8
