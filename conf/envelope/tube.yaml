# A tube around the reference: x_d - lower_width < x1 < x_d + upper_width [rad]
# (1 rad each side by default); set final_*_width and tau [s] for a width
# shrinking exponentially. Keys: heli_cli/config/schema.py: TubeConfig.
defaults:
  - base_tube
  - _self_
