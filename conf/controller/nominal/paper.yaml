# The controller's nominal model is Table 1 (heli_cli/model/plant.py: PlantParams)
# whatever the simulated plant is, so `plant.M_o=1.3 controller/nominal=paper` is a
# model mismatch (DeltaN != 0).
defaults:
  - base_nominal_paper
  - _self_
