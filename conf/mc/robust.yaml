# A robustness study: 1000 plants with every Table 1 parameter but g_o within +-20 %,
# disturbance amplitude within +-20 % and a random phase per axis, from seed 0.
# The controller's nominal model stays Table 1 (DeltaN != 0).
defaults:
  - base_mc
  - _self_
n: 1000
plant_spread: 0.2
disturbance_amplitude_spread: 0.2
disturbance_phase: true
