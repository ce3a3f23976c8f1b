# A C^2 (quintic) step from start to end over [t0, t0 + duration] [rad, s]
# (defaults: heli_cli/config/schema.py: SmoothStepConfig).
defaults:
  - base_smooth_step
  - _self_
