# Baseline: LQR about the reference, K from the model linearised at rest at
# pitch trim_pitch, plus model feedforward along the reference.
# Weights q, r and trim_pitch: heli_cli/config/schema.py: LQRConfig.
defaults:
  - base_lqr
  - nominal: same
  - _self_
