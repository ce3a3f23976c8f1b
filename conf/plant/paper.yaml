# Table 1 of the paper (Quanser 2-DOF helicopter): the values and units are
# heli_cli/model/plant.py: PlantParams, the schema's defaults.
defaults:
  - base_plant
  - _self_
