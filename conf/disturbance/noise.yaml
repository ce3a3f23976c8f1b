# Band-limited noise: `components` random-phase sinusoids below `cutoff` [rad/s],
# standard deviation std [rad/s^2] per axis, from a recorded seed
# (defaults: heli_cli/config/schema.py: NoiseDisturbanceConfig).
defaults:
  - base_noise
  - _self_
